# Push-T with image observations: the policy sees the 96 x 96 RGB frame and the agent position
# (DP's image Push-T: obs keys image [3, 96, 96] and agent_pos [2]). The dataset stage collects
# every key (env.pusht.obs: all); the policy takes only these two.
dataset:
  obs_keys: [agent_pos, image]
  val_ratio: 0.05
