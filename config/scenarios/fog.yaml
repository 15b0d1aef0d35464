# A simulated vineyard scenario (format: docs/simulator.md). Colours are 0-255 RGB.
name: fog
description: The default row on a foggy morning (as in Piacenza) - colours fade and depth drops out with distance.
targets: trunk
rows:
  count: 1
  vines: 8
  vine_spacing: 0.8
  jitter: 0.02
  origin: [0.0, 0.0]
  heading: 0.0
trunk:
  diameter: 0.08
  height: 1.0
  colour: [110, 75, 40]    # bark brown
  colour_jitter: 8         # per-vine variation of each channel
posts: {every: 5, height: 1.6, width: 0.08, colour: [128, 128, 128]}
wire: {enabled: true, height: 0.9, diameter: 0.006, colour: [90, 90, 95]}
ground: {colour: [96, 104, 72]}
sky: {colour: [178, 200, 222]}
start: [-1.5, -1.0, 0.0]   # x, y, yaw in map
weather:
  fog: {density: 0.25, colour: [200, 200, 205], dropout: 0.8}
  light: 0.8
