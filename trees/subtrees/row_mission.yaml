# The paper's mission for one row, as a reusable template (docs/mission.md):
#   start row -> initial search -> row fit -> loop { next vine (or a relaxed look one spacing past the
#   last vine, or look ahead and re-detect) -> visit it, or step back, re-detect and try once more, or skip it and record why -> re-detect and refit }
#   -> camera still seeing? -> look again at every gap where a vine should be (gap_relook.yaml) -> row complete (else a clear camera fault, FAILURE); a row with
#   skipped, failed or suspected-missing vines beyond max_* ends the run "incomplete", exit 4.
# trees/vineyard_row.yaml and trees/lab_red_balls.yaml instantiate it.
imports:
  - sense_row.yaml
  - approach_and_prune.yaml
  - gap_relook.yaml
params:
  cluster_radius: 0.3      # clustering window r (m)
  min_hits: 2              # a track is a vine once hits > min_hits (the paper: 2)
  min_views: 1             # and once seen from this many robot positions (1: the paper; see docs/accuracy.md)
  view_separation: 0.3     # viewpoints this far apart (m) are distinct
  stale_after: 20.0        # unconfirmed tracks unseen for this long (mission s) are dropped; 0 never
  range_weighting: true    # weigh detections by 1/range^4 in the rolling average (near views win, docs/accuracy.md); false: the paper's eq. 1
  min_vines: 3             # confirmed vines the initial search needs
  search_timeout: 30.0     # mission seconds for the initial search
  search_step: 0.0         # metres the initial search walks (a second viewpoint, for min_views 2; -0.4 steps back); 0 stands still
  lateral_tolerance: 0.25  # vines further than this (m) from the row line are another row's, or clutter beside it (the paper's method: 0.4)
  behind_tolerance: 0.25   # a vine this far (m) behind the arm base still counts as ahead
  same_vine_radius: 0.4    # a vine this close (m) to a handled one is the same trunk seen twice
  same_vine_fraction: 0.65 # ... or this close in spacings once the spacing is known: a row post stands half a spacing from two vines; 0 off
  look_ahead: 2.0          # metres walked down the row before concluding it is done
  backstep: 0.6           # before a vine is skipped, step back this far (m) up the row, re-detect and try once more; 0 disables
  camera_max_age: 5.0      # the row is declared done only with a frame this fresh (s) and depth
  row_side: nearest        # the line worked: nearest, left, right, or arm (the robot profile's arm side)
  expected_vines: 0        # vines the row holds when known; 0 unknown
  gap_factor: 1.5          # a gap of more than this many spacings holds a suspected-missing vine
  max_skipped: 0           # a complete row has at most this many skipped vines (more: exit 4, "row incomplete")
  max_failed: 0            # ... vines whose pruning failed
  max_missing: 0           # ... suspected-missing vines (raise it for a row with known dead plants)
  crowded_fraction: 0.33   # two vines handled nearer each other along the row than this many spacings are not both vines: incomplete; 0 off
subtrees:
  row_mission:
    tree:
      sequence:
        name: RowMission
        memory: true
        children:
          - StartRow:
              name: StartRow
              ports: {radius: "${cluster_radius}", min_hits: "${min_hits}", min_views: "${min_views}", view_separation: "${view_separation}", stale_after: "${stale_after}", range_weighting: "${range_weighting}", spacing: "${row_spacing}", spacing_fraction: "${cluster_spacing_fraction}", filter: "{filter}", book: "{book}"}
          - InitialSearch:
              name: InitialSearch
              ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", filter: "{filter}", min_vines: "${min_vines}", timeout: "${search_timeout}", step: "${search_step}", tracks: "{tracks}"}
          - FitRow:
              name: FitRow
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
                row_heading: "${row_heading}"
                heading_tolerance: "${heading_tolerance}"
                spacing: "${row_spacing}"
                side: "${row_side}"
          - selector:
              name: Row
              memory: true
              children:
                - repeat:
                    name: EveryVine
                    num_success: -1
                    child:
                      sequence:
                        name: Vine
                        memory: true
                        children:
                          - selector:
                              name: FindVine
                              memory: true
                              children:
                                - SelectNextVine:
                                    name: SelectNextVine
                                    ports: {tracks: "{tracks}", row: "{row}", book: "{book}", lateral_tolerance: "${lateral_tolerance}", behind_tolerance: "${behind_tolerance}", same_vine_radius: "${same_vine_radius}", same_vine_fraction: "${same_vine_fraction}", spacing: "${row_spacing}", vine: "{vine}"}
                                - subtree: {id: end_look, name: EndLook, ports: {book: "{book}", tracks: "{tracks}", row: "{row}", filter: "{filter}", vine: "{vine}"}}
                                - sequence:
                                    name: LookAhead
                                    memory: true
                                    children:
                                      - LookAhead: {name: LookAheadGoal, ports: {row: "{row}", distance: "${look_ahead}", goal: "{look_goal}"}}
                                      - NavigateTo: {name: WalkAhead, ports: {goal: "{look_goal}", timeout: "${nav_timeout}"}}
                                      - subtree: {id: sense_row, name: SenseAhead, ports: {filter: "{filter}", tracks: "{tracks}", row: "{row}"}}
                                      - SelectNextVine:
                                          name: SelectAfterLookAhead
                                          ports: {tracks: "{tracks}", row: "{row}", book: "{book}", lateral_tolerance: "${lateral_tolerance}", behind_tolerance: "${behind_tolerance}", same_vine_radius: "${same_vine_radius}", same_vine_fraction: "${same_vine_fraction}", spacing: "${row_spacing}", vine: "{vine}"}
                          - selector:
                              name: VisitOrSkip
                              memory: true
                              children:
                                - subtree: {id: approach_and_prune, name: Visit, ports: {vine: "{vine}", row: "{row}", book: "{book}", filter: "{filter}", stride: "{stride}", aligned_at: "{aligned_at}"}}
                                - sequence:
                                    name: LookAgain
                                    memory: true
                                    children:
                                      - BackStepGoal: {name: BackStepGoal, ports: {vine: "{vine}", row: "{row}", book: "{book}", distance: "${backstep}", goal: "{back_goal}"}}
                                      - NavigateTo: {name: StepBack, ports: {goal: "{back_goal}", timeout: "${nav_timeout}"}}
                                      - subtree: {id: sense_row, name: ReLook, ports: {filter: "{filter}", tracks: "{tracks}", row: "{row}"}}
                                      - subtree: {id: approach_and_prune, name: VisitAgain, ports: {vine: "{vine}", row: "{row}", book: "{book}", filter: "{filter}", stride: "{stride}", aligned_at: "{aligned_at}"}}
                                - MarkVine: {name: Skip, ports: {vine: "{vine}", book: "{book}", status: skipped, reason: unreachable}}
                          - failure_is_success:
                              name: KeepGoing
                              child:
                                subtree: {id: sense_row, name: Redetect, ports: {filter: "{filter}", tracks: "{tracks}", row: "{row}"}}
                - sequence:
                    name: EndRow
                    memory: true
                    children:
                      - CameraHealthy: {name: CameraHealthy, ports: {max_age: "${camera_max_age}"}}
                      - subtree: {id: gap_relook, name: Gaps, ports: {book: "{book}", row: "{row}", tracks: "{tracks}", filter: "{filter}", stride: "{stride}", aligned_at: "{aligned_at}"}}
                      - RowComplete:
                          name: RowComplete
                          ports: {book: "{book}", tracks: "{tracks}", row: "{row}", lateral_tolerance: "${lateral_tolerance}", spacing: "${row_spacing}", gap_factor: "${gap_factor}", expected_vines: "${expected_vines}", max_skipped: "${max_skipped}", max_failed: "${max_failed}", max_missing: "${max_missing}", crowded_fraction: "${crowded_fraction}", same_vine_radius: "${same_vine_radius}", same_vine_fraction: "${same_vine_fraction}"}
