# D3IL's real Avoiding demonstrations, imported with
#   build/hcp import d3il PATH/TO/avoiding/data --out data/avoiding_d3il.h5
dataset:
  path: data/avoiding_d3il.h5
  obs_keys: [state]
  val_ratio: 0.05
