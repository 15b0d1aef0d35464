# Perception settings: the segmenters `make_detector(name)` and `vinum detector` know,
# and how a trunk point is taken from a mask. Read by vinum_bt/perception/config.py.
#
# Colour ranges are HSV on OpenCV's scale: hue 0-179, saturation and value 0-255.
# Tune them with `vinum detector predict IMAGE --segmenter NAME -o overlay.png`.

trunk_point:
  method: center            # center (the paper's; most accurate, docs/perception.md) | lower_band | bottom_center
  band: 0.3                 # lower_band: the lowest fraction of the mask's height
  axis_correction: true     # move from the visible surface to the trunk axis (half the mask width)
  edge_margin_px: 1         # drop masks this close to the left/right edge (a cut-off trunk's centre is off)

segmenters:
  bark:                     # the simulator's trunk bark, about RGB(110, 75, 40) -> HSV(15, 162, 110)
    kind: colour
    label: trunk
    ranges:
      - {low: [8, 110, 35], high: [22, 230, 190]}
    open_px: 3
    close_px: 7
    min_area_px: 150

  bark_robust:              # bark of any brown-to-grey shade, in fog and low light too; learns the row's own bark (adapt)
    kind: colour
    label: trunk
    ranges:                 # the envelope, bark's natural range: red-orange to yellow hue, not the grass's green (H ~38, S ~80),
      - {low: [0, 20, 20], high: [30, 230, 200]}      # saturation above a grey post's (S < 20), value above the shadows'
      - {low: [31, 20, 20], high: [36, 55, 200]}      # grey bark's yellowish tint: at low saturation only (grass is S 69-88)
      - {low: [165, 20, 20], high: [179, 230, 200]}   # grey bark's reddish tint, past hue 0
      - {low: [31, 20, 20], high: [50, 90, 200], above_ground: true}  # grey bark's green-yellow cast: the grass's own colour,
                                                                      # so only where depth shows the pixel standing clear of the ground
    ground_clearance_m: 0.06  # ... by this much (metres) ...
    ground_range_m: 8.0       # ... and nearer than this (metres): farther, the depth's noise lifts the ground itself past the clearance
    open_px: 3
    close_px: 7
    min_area_px: 150
    adapt: true             # learn the row's bark window inside the envelope from the first trunks (docs/perception.md)
    adapt_trunks: 6         # trunk-shaped blobs learned from before the window narrows

  red_balls:                # the lab's red balls, about RGB(200, 30, 30): red wraps around hue 0
    kind: colour
    label: ball
    ranges:
      - {low: [0, 120, 60], high: [6, 255, 255]}
      - {low: [172, 120, 60], high: [179, 255, 255]}
    open_px: 3
    close_px: 5
    min_area_px: 60

  maskrcnn:                 # torchvision Mask R-CNN; a checkpoint from `vinum detector train`
    kind: maskrcnn
    # variant: mobilenet_v3 # optional check: mobilenet_v3 (light) | resnet50_fpn_v2; the checkpoint knows its own
    checkpoint: ""          # a file from `vinum detector train`; "": the cached model of `vinum detector train --preset sim`
    device: auto            # auto (cuda when available) | cpu | cuda | cuda:N
    min_size: 0             # shorter image side the network sees (0: the size it was trained at)
    max_size: 0             # longer-side cap (0: the checkpoint's)
    score_threshold: 0.5
    mask_threshold: 0.5
    detections_per_img: 20
    label: trunk            # which class the trunk detector keeps
    threads: 0              # torch CPU threads (0: torch's default; 1 is fastest on a loaded machine)
