# Avoiding-Sim (D3IL's obstacle avoidance) in MuJoCo: docs/envs_avoiding.md. These are the
# defaults of envs/avoiding/avoiding_settings.h, listed so that experiments can see and override them.
env:
  type: avoiding
  avoiding:
    max_steps: 250        # control steps per episode (D3IL)
    substeps: 35          # physics steps of `timestep` per control step (D3IL)
    timestep: 0.001       # s (D3IL)
    max_delta: 0.0125     # m, per-axis clip of an action (the largest step in D3IL's demos)
    start_noise: 0.0      # m, uniform start perturbation per axis (D3IL: none)
    render_size: 256      # px
    controller:           # PD position controller, fitted to D3IL's demos
      frequency_hz: 1.265
      damping_ratio: 0.25
      max_accel: 0.0      # m/s^2; 0 = unlimited
      command_delay: 0    # control steps
    expert:               # the scripted demonstrator of `hcp collect avoiding`
      speed_min: 0.0095   # m per step
      speed_max: 0.0125   # m per step
      speed_wobble: 0.12  # relative
      margin: 0.012       # m, planned clearance to the cylinders
      spread: 0.045       # m, how far outside the outer cylinders a path may pass
      max_pause: 8        # steps of idle start, at most
      max_lag: 0.035      # m, slow down while |des - c| exceeds this
