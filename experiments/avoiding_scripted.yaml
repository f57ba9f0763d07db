# HCP on Avoiding-Sim with scripted demonstrations, stage by stage (the experiment pipeline of
# `hcp run` will chain these):
#   build/hcp collect avoiding --episodes 96 --seed 0 --out data/avoiding_scripted.h5
#   build/hcp train experiments/avoiding_scripted.yaml                       # -> RUN_T/teacher.ckpt
#   build/hcp distill experiments/avoiding_scripted.yaml --teacher RUN_T/teacher.ckpt
#   build/hcp eval experiments/avoiding_scripted.yaml --student RUN_S/student.ckpt  # sampler: hcp
#   build/hcp eval experiments/avoiding_scripted.yaml --teacher RUN_T/teacher.ckpt sampler.type=ddpm
name: avoiding_scripted
defaults: [runtime/default, policy/unet_small, diffusion/paper_k80, train/teacher, distill/ctm_dsm,
           env/avoiding, sampler/hcp]
runtime:
  numerics: portable  # the same table on any x86-64 CPU with AVX2 + FMA (docs/reproducibility.md)
dataset:
  path: data/avoiding_scripted.h5
  obs_keys: [state]
  val_ratio: 0.05
eval:
  episodes: 100        # the paper's trials per task
  num_envs: 10         # envs per batched policy call
  seed: 0
  video_episodes: [0]
