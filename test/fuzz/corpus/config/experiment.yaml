name: e
defaults: [runtime/default, env/avoiding]
train: {steps: 10, lr: 1.0e-3}
methods:
  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 5}}}
