# Quickstart (`scripts/run.sh`, or `build/hcp run`): HCP on Avoiding-Sim end to end on a CPU.
#   dataset   480 scripted expert demonstrations, 20 per mode (collected in seconds)
#   teacher   DDPM, K = 80, a small 1-D UNet, short training
#   student   consistency distillation from the teacher (docs/method.md): one student for every
#             jump time the methods below declare (54, the relabelled 74 and 79 among them; the
#             chain's 28; the switch-time rule's), on the teacher's trajectories from their starts
#   eval      100 episodes (fixed seeds) per method; the table is printed at the end
# Budget: at most 15 minutes after the build on a 2-core CPU (docs/experiments.md has the
# measured times). The teacher is far shorter than the paper's: read the numbers as what this
# budget buys, not as the paper's table (that is experiments/table1_sim.yaml).
name: quickstart
description: HCP on Avoiding-Sim with scripted demos, a small UNet and short training (CPU budget)
defaults: [runtime/default, policy/unet_small, diffusion/paper_k80, train/teacher, distill/ctm_dsm,
           env/avoiding, sampler/hcp]
runtime:
  numerics: portable  # the same table on any x86-64 CPU with AVX2 + FMA (docs/reproducibility.md)
collect:
  episodes: 480        # 20 per mode; collection takes seconds
  seed: 0
dataset:
  obs_keys: [state]
  val_ratio: 0.05
policy:
  unet:
    down_dims: [32, 64, 128]   # 1.34 M parameters: ~3x the steps/s of unet_small's [64, 128, 256]
train:                 # measured settings (docs/experiments.md): batch 128 buys the most per second
  steps: 6000         # 4000 before issue 18's faster training: DP-ddpm 70-75% then, 88% now
  batch_size: 128
  lr: 2.0e-3
  warmup_steps: 150
  val_every: 1000
  checkpoint_every: 1000
distill:              # the targets are the teacher's trajectories, made once (docs/method.md):
  steps: 2000          # a step costs no teacher NFE, so 2000 steps and the 4096 trajectories fit
  batch_size: 64       # the time 800 steps with 8 teacher NFE each took before (measured)
  lr: 3.0e-4
  warmup_steps: 50
  val_every: 400
  checkpoint_every: 400
eval:
  episodes: 100        # the paper's trials per task
  num_envs: 10         # envs per batched policy call
  seed: 0
  video_episodes: [0]
tasks:
  - {name: Avoiding-Sim}
methods:
  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}          # NFE 80
  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 50, ddim: {eta: 0.0}}}}  # NFE 50
  # The high-noise rows jump from t_c = 54 after the affine relabel of the top of the ODE
  # (sampler.relabel_to; docs/method.md, "The jump from high noise"): the 5-step prefix's x_74
  # (folded into its last step, NFE 6) and x_79 (one teacher step for the ray's mean, NFE 2).
  - {name: HCP w/o t_s* (t_c = 54), set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 5, relabel_to: 54}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP t_s* auto, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: auto}}}  # N_s selected by the switch-time rule (docs/switch_time.md)
  - {name: Consistency (t_c = 54), set: {sampler: {type: consistency, relabel_to: 54}}}   # NFE 2
  # Two jumps (CTM's gamma = 0 move along the student's own estimate): 5 steps, relabel, jump
  # from 54, back to t = 28 on the line through x_54 and that estimate, jump again. NFE 7.
  - {name: HCP 5+1+1, set: {sampler: {type: hcp_chain, num_inference_steps: 0, prefix_steps: 5, relabel_to: 54, hcp_chain: {chain_times: [28], gamma: 0.0}}}}
  # The bounds of every student row at the same t_s and seeds (docs/method.md): the teacher's own
  # clipped DDIM from x_{t_s} (what a perfect student returns) and its one-step denoiser there
  # (what a mode-averaging student returns); the table's "Gap closed" is measured between them.
  - {name: HCP ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 25}}}    # NFE 80
  - {name: HCP denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 25}}}  # NFE 26
  - {name: HCP w/o t_s* ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP w/o t_s* denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: Consistency ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0}}}    # DDIM from x_79
  - {name: Consistency denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 0}}}  # x0_hat at 79
