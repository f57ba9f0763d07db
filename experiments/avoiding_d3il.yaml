# Table I's methods on D3IL's real Avoiding human demonstrations (96 demos, all 24 modes), with
# the paper's settings. The data comes from D3IL's repository (it cannot be downloaded at run
# time); import it once:
#   build/hcp import d3il PATH/TO/d3il/environments/dataset/data/avoiding/data --out data/avoiding_d3il.h5
#   build/hcp run experiments/avoiding_d3il.yaml
# The pipeline keys the teacher on the file's digest: a re-imported, changed file retrains.
name: avoiding_d3il
description: Table I's methods on D3IL's Avoiding human demonstrations (paper settings)
defaults: [table1_sim.yaml]
dataset:
  path: data/avoiding_d3il.h5
tasks:
  - {name: Avoiding-D3IL, set: {env.type: avoiding}}
