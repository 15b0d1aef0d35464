# IIT's HyQReal with a Kinova Gen3 arm and a ZED stereo camera (the paper's field robot).
# Units: metres, seconds, radians. See docs/simulator.md for what every number means.
name: hyqreal
description: HyQReal (1.3 m, 140 kg) with a front arm mount and a ZED camera
approach:
  offset_d: 0.9            # the paper's d: trunk -> desired arm-base point, along the row normal
  arm_mount: [0.55, 0.0]   # arm base in base_link (x forward, y left)
  arm_side: left
body:
  kind: box                # a proxy box of HyQReal's size
  size: [1.3, 0.6, 0.4]    # length, width, height
  mass: 140.0
  base_height: 0.7
  colour: [0.25, 0.25, 0.28]
camera:
  model: ZED
  resolution: [672, 376]   # ZED VGA mode
  intrinsics: {fx: 350.0, fy: 350.0, cx: 336.0, cy: 188.0}
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
  mount:
    xyz: [0.7, 0.0, 0.15]  # in base_link
    rpy: [0.0, 0.2, 0.35]  # pitched down, turned towards the arm side
  depth_range: [0.3, 20.0]
  noise:
    sigma_at_1m: 0.004     # depth std = sigma_at_1m * z^2 (stereo, 12 cm baseline)
    dropout: 0.01
  fps: 15
motion:
  max_speed: 0.5
  max_lateral_speed: 0.25
  max_turn_rate: 0.5
  goal_tolerance: 0.15     # the locomotion controller stops within 15 cm of the goal
  yaw_tolerance: 0.08
  gain: 1.2
errors:                    # calibrated: benchmarks/sim_calibrate.py, docs/simulator.md "Calibration"
  # the paper's method through the tree, default_row, seeds 0-7: 20.1 +- 18.5 cm
  # (paper 21.5 +- 17.6; seeds 0-15: 20.4 +- 15.5). The spread is per-run: a heavy
  # robot on soil misjudges its stride by several percent, and that bias, carried
  # open loop along the row, gives the long tail; the 15 cm stopping band and slip
  # give the floor.
  scale_sigma: 0.075           # stride-length bias, drawn once per run
  heading_bias_per_metre: 0.015  # yaw bias (rad per metre walked), drawn once per run
  drift_per_metre: 0.06        # position random walk (m per sqrt(m) walked): foot slip of 140 kg on soil
  heading_noise_per_metre: 0.01  # yaw random walk (rad per sqrt(m) walked)
  # turning on the spot slips too; an assumption, not calibrated (the paper reports no
  # turning error): a third of the walking slip per sqrt(rad) turned
  turn_slip_per_radian: 0.02     # position random walk (m per sqrt(rad) turned)
  turn_heading_noise_per_radian: 0.01  # yaw random walk (rad per sqrt(rad) turned)
pruning:
  duration: 6.0
  failure_probability: 0.0
