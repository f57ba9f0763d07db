# The quickstart on Push-T-Sim (Box2D): the same budget-sized teacher, student and methods as
# quickstart.yaml, on 200 scripted Push-T demonstrations of both modes with state observations.
# Its stages live in the quickstart's folder (run.stages_of), so experiments/ablation_prefix.yaml
# reuses them. docs/envs_pusht.md has the measured times and results.
#   build/hcp run experiments/quickstart_pusht.yaml
name: quickstart_pusht
description: HCP on Push-T-Sim with scripted demos, a small UNet and short training (CPU budget)
defaults: [quickstart.yaml]
run:
  stages_of: quickstart
tasks:
  - name: Push-T-Sim
    set: {env.type: pusht, env.pusht.obs: state, collect.episodes: 200}
