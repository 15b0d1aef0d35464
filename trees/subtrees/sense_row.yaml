# Re-detect and refit: look at a few new frames, merge their trunks into the row's
# clustering filter, and update the row line with the vines confirmed so far.
# Used by trees/vineyard_row.yaml and trees/lab_red_balls.yaml (see docs/mission.md).
params:
  segmenter: bark            # bark (simulated trunks), red_balls (the lab), maskrcnn
  trunk_point: lower_band    # center (the paper), lower_band, bottom_center
  detect_timeout: 10.0       # mission seconds to wait for one frame's detections
  redetect_frames: 3         # new frames looked at per re-detection
  row_method: determinant    # initial row fit: determinant (paper) or ransac
  epsilon: 0.1               # determinant test |det| <= epsilon (m^2)
  min_line_points: 3         # vines a row line must hold
  ransac_threshold: 0.15     # RANSAC inlier distance (m)
  ransac_iterations: 200     # RANSAC hypotheses per line
  row_band: 0.4              # row update: vines within this distance (m) of the line refine it
  row_window: 2.5            # ... and within this distance (m) along the row of the robot: a curved row's local tangent; 0 the whole row (the paper's straight line)
  row_heading: 0.0           # layout prior: the row's heading (rad) relative to the robot's at the first fit
  heading_tolerance: 0.6     # row fits further off it (rad), or later off the direction of travel, are rejected; 1.571 accepts any
  row_spacing: 0.0           # layout prior: the vine spacing (m) when known (0: unknown, estimated for gaps)
  cluster_spacing_fraction: 0.3 # the clustering window (cluster_radius) narrows to this fraction of the spacing once it is known (a post half a close spacing from a vine stays its own track); 0 off
subtrees:
  sense_row:
    tree:
      sequence:
        name: SenseRow
        memory: true
        children:
          - repeat:
              name: Frames
              num_success: ${redetect_frames}
              child:
                sequence:
                  name: DetectAndFilter
                  memory: true
                  children:
                    - DetectTrunks:
                        name: DetectTrunks
                        ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", timeout: "${detect_timeout}", detections: "{detections}"}
                    - FilterDetections:
                        name: FilterDetections
                        ports: {detections: "{detections}", filter: "{filter}", row: "{row}", spacing: "${row_spacing}", spacing_fraction: "${cluster_spacing_fraction}", tracks: "{tracks}"}
          - FitRow:
              name: UpdateRow
              ports:
                tracks: "{tracks}"
                previous: "{row}"
                row: "{row}"
                method: "${row_method}"
                epsilon: "${epsilon}"
                min_points: "${min_line_points}"
                ransac_threshold: "${ransac_threshold}"
                ransac_iterations: "${ransac_iterations}"
                band: "${row_band}"
                window: "${row_window}"
                heading_tolerance: "${heading_tolerance}"
                spacing: "${row_spacing}"
