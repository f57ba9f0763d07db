# Quickstart: `scripts/run.sh` runs this file. It grows into the small end-to-end experiment
# (collect -> teacher -> student -> evaluation) as the pipeline stages land; today it prepares a
# run folder and runs the system check.
name: quickstart
description: Smallest end-to-end HCP experiment on this machine.
defaults: [runtime/default]
runtime:
  seed: 0
