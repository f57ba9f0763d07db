# The paper's teacher (DDPM, K = 80) on D3IL's Avoiding human demonstrations.
# First: build/hcp import d3il PATH/TO/avoiding/data --out data/avoiding_d3il.h5
name: teacher_d3il_avoiding
defaults: [runtime/default, dataset/d3il_avoiding, policy/unet_small, diffusion/paper_k80, train/teacher]
runtime:
  numerics: portable  # the same table on any x86-64 CPU with AVX2 + FMA (docs/reproducibility.md)
