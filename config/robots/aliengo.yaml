# Unitree Aliengo with an Intel RealSense D435 (the paper's lab robot; no arm: a laser
# pointer on the torso marks where it arrived). Units: metres, seconds, radians.
name: aliengo
description: Unitree Aliengo (0.61 m, 21 kg) with a RealSense D435
approach:
  offset_d: 0.5            # the paper's d for the lab runs
  arm_mount: [0.0, 0.0]    # the laser pointer at the torso centre
  arm_side: left
body:
  kind: urdf
  urdf: aliengo/aliengo.urdf   # from pybullet_data
  size: [0.61, 0.3, 0.15]
  mass: 21.0
  base_height: 0.48
camera:
  model: D435
  resolution: [424, 240]   # a native D435 mode
  intrinsics: {fx: 305.0, fy: 305.0, cx: 212.0, cy: 120.0}
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
  mount:
    xyz: [0.35, 0.0, 0.05]
    rpy: [0.0, 0.25, 0.3]
  depth_range: [0.2, 10.0]
  noise:
    sigma_at_1m: 0.004     # depth std = sigma_at_1m * z^2 (5 cm baseline)
    dropout: 0.01
  fps: 15
motion:
  max_speed: 0.4
  max_lateral_speed: 0.2
  max_turn_rate: 0.8
  goal_tolerance: 0.025    # the controller stops within 2.5 cm of the goal
  yaw_tolerance: 0.05
  gain: 1.5
errors:                    # calibrated: benchmarks/sim_calibrate.py, docs/simulator.md "Calibration"
  # the paper's method through the tree, seeds 0-7: default_row 3.4 +- 2.1 cm, lab_red_balls
  # 3.4 +- 6.9 cm (a phantom track of two merged far balls; 2.2 +- 1.0 without it); paper 3.4 +- 2.2
  scale_sigma: 0.005            # stride-length bias, drawn once per run
  heading_bias_per_metre: 0.003  # yaw bias (rad per metre walked), drawn once per run
  drift_per_metre: 0.01          # position random walk (m per sqrt(m) walked)
  heading_noise_per_metre: 0.003 # yaw random walk (rad per sqrt(m) walked)
  # turning on the spot: an assumption, not calibrated, a third of the walking slip
  turn_slip_per_radian: 0.0035   # position random walk (m per sqrt(rad) turned)
  turn_heading_noise_per_radian: 0.003  # yaw random walk (rad per sqrt(rad) turned)
pruning:
  duration: 2.0            # a dwell: Aliengo has no arm
  failure_probability: 0.0
