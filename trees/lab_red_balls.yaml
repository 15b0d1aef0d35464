# The paper's lab experiment: red balls about 0.8 m apart stand in for trunks, found by
# colour segmentation; the robot (Aliengo in the paper) approaches each ball in turn,
# pauses for an automated task and re-detects, until the row is finished.
# Run with the lab scenario and robot: `vinum run lab_red_balls --scenario lab_red_balls --robot aliengo`.
name: lab_red_balls
description: The lab trial - approach five red balls about 0.8 m apart, one after another.
imports:
  - subtrees/row_mission.yaml
params:
  segmenter: red_balls
  trunk_point: center      # a ball's mask centre is its centre (the paper's point)
  cluster_radius: 0.25     # balls are smaller and closer to the camera than trunks
  row_method: determinant
  look_ahead: 1.5
tree:
  subtree: {id: row_mission, name: LabRedBalls}
