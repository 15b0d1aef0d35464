# The paper's lab experiment: five red balls on the floor about 0.8 m apart.
name: lab_red_balls
description: The paper's lab setup - five red balls about 0.8 m apart on a grey floor.
targets: ball
rows:
  count: 1
  vines: 5
  vine_spacing: 0.8
  jitter: 0.03
  origin: [0.0, 0.0]
  heading: 0.0
ball:
  radius: 0.07
  height: 0.07             # centre height: lying on the floor
  colour: [200, 30, 30]    # red
posts: {enabled: false}
wire: {enabled: false}
ground: {colour: [150, 150, 150]}
sky: {colour: [225, 225, 225]}
start: [-1.2, -0.6, 0.0]
