# The quickstart once per training seed (run.seeds; docs/experiments.md, "Seed-to-seed spread"):
# each row's success over 3 seeds (mean and range) next to the pooled 95% interval, so that a
# reader knows which differences between the quickstart's rows are larger than retraining moves
# them. Seed 0 is the quickstart itself: its stages (run.stages_of) are reused when the quickstart
# has run, and seeds 1 and 2 share its dataset. About 3 x the quickstart's time on a 2-core CPU
# (README has the measured table and time).
name: quickstart_seeds
description: the quickstart over training seeds 0, 1 and 2 (the seed-to-seed spread of every row)
defaults: [quickstart.yaml]
run:
  seeds: [0, 1, 2]
  stages_of: quickstart
