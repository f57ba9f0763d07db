# Push-T-Sim (Diffusion Policy's Push-T) in Box2D: docs/envs_pusht.md. These are the defaults of
# envs/pusht/pusht_settings.h, listed so that experiments can see and override them.
env:
  type: pusht
  pusht:
    max_steps: 300          # control steps per episode (DP)
    sim_hz: 100             # physics steps per second (DP)
    control_hz: 10          # actions per second (DP)
    k_p: 100.0              # PD gains of the agent (DP)
    k_v: 20.0
    success_threshold: 0.95 # coverage of the goal T (DP)
    obs: all                # state | keypoints | image | all ("state" is always returned)
    image_size: 96          # px, the image observation (DP)
    render_size: 512        # px, figures and videos
    expert:                 # the scripted demonstrator of `hcp collect pusht`
      contact_spacing: 8.0  # px between candidate contact points on the T's outline
      num_depths: 5         # candidate push depths per contact point
      min_depth: 0.5        # px, shallowest push
      depth_per_error: 1.5  # deepest push, times the current pose error
      max_depth: 40.0       # px, cap of the deepest push
      push_steps: 5         # control steps per push
      pre_push_gap: 4.0     # px between the agent and the T before a push
      travel_gap: 2.0       # px, least predicted gap to the T while travelling
      orbit_clearance: 14.0 # px, extra radius of the circle the agent travels on around the T
      orbit_step: 0.6       # rad, how far ahead on that circle the travel target lies
      travel_weight: 1.0e-4 # travel cost per px, in units of the current pose error
      min_first_sweep: 0.4  # rad, least sweep around the T before the first push (the mode)
      arrive_tol: 2.0       # px from the pre-push point at which the push starts
