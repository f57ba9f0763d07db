# Push-T on Diffusion Policy's own 206 human demonstrations (pusht_cchi_v7_replay.zarr), with
# DP's low-dim observation (its 9 block keypoints and the agent, 20 values) and every method row
# of the quickstart with its ODE ceiling and denoiser floor. Import the demos once:
#   build/hcp import zarr ../shared/data/dp_pusht/pusht_cchi_v7_replay.zarr --out data/pusht_dp.h5 --no-images
#   build/hcp run experiments/pusht_dp.yaml
# All 206 episodes are used, 2% held out for validation (DP trains on at most 90 of them; more
# demos buy more at a CPU budget). Tables give Acc. (coverage > 0.95) and DP's Score (the mean of
# each episode's max clip(coverage / 0.95)); DP publishes the Score (docs/envs_pusht.md).
# Budget: at most 60 minutes from an empty run folder on a 2-core CPU (docs/envs_pusht.md has the
# measured times and results).
name: pusht_dp
description: HCP on Push-T with Diffusion Policy's human demos and keypoint observations (CPU budget)
defaults: [quickstart.yaml]
dataset:
  path: data/pusht_dp.h5
  obs_keys: [keypoints]
  val_ratio: 0.02
train:                # the quickstart's recipe, 2.5x longer (the measured curve: docs/envs_pusht.md)
  steps: 15000
  val_every: 3000
  checkpoint_every: 3000
  keep_last: 10       # every checkpoint stays, for the curve of Score against training time
env:                  # also what `hcp eval` and `hcp train` of this file use
  type: pusht
  pusht: {obs: keypoints}
tasks:
  - name: Push-T (DP demos)
    set: {env.type: pusht, env.pusht.obs: keypoints}
