# The paper's lab experiment: red balls about 0.8 m apart stand in for trunks, found by
# colour segmentation; the robot (Aliengo in the paper) approaches each ball in turn,
# pauses for an automated task and re-detects, until the row is finished.
# `vinum run lab_red_balls` runs it in the lab's world with the Aliengo (the defaults
# below); `--scenario` and `--profile` choose others.
name: lab_red_balls
description: The lab trial - approach five red balls about 0.8 m apart, one after another.
defaults: {scenario: lab_red_balls, profile: aliengo}
imports:
  - subtrees/row_mission.yaml
# Our method by default (docs/accuracy.md): closed-loop arrival to 1 cm on the ball's
# fitted centre. The paper's: --set closed_loop=false --set trunk_point=center
params:
  segmenter: red_balls
  trunk_point: sphere      # the centre of the ball's silhouette cone (a ball cut by the image edge too); center: the paper's mask centre
  closed_loop: true        # false: the paper's open loop
  residual_tolerance: 0.01 # the Aliengo lands within 2-3 cm open loop: correct what is above 1 cm
  sight_range: 2.0         # landmarks within 2 m: depth noise (0.4 cm x z^2) is 3.6 cm at 3 m, more than the 1 cm asked for here
  cluster_radius: 0.25     # balls are smaller and closer to the camera than trunks
  row_method: ransac       # as on the vineyard rows; determinant (the paper's eq. 2) finds no line through seed 7's four balls
  look_ahead: 1.5
tree:
  subtree: {id: row_mission, name: LabRedBalls}
