# The gap re-look (docs/mission.md): before the row is declared complete, every gap where
# the row's spacing expects a vine (longer than gap_factor spacings between the vines
# handled, or short of expected_vines at the row's end) is looked at again from a pose
# that sees it, with relaxed detection thresholds; a vine found there is visited like any
# other, one still not found stays a gap (RowComplete records it suspected missing).
# Used by row_mission.yaml's EndRow; behaviours/gap_relook.py holds its leaves.
imports:
  - approach_and_prune.yaml
params:
  gap_relook: true         # look at gaps again before the row is declared complete; false: straight to RowComplete
  relook_frames: 5         # frames looked at at each gap (relaxed thresholds; one without detections still counts); a vine needs hits > min_hits
  relook_max: 4            # gaps looked at again per row at most
  relook_radius: 0.3       # a vine this close (m) to the expected position fills the gap
subtrees:
  gap_relook:
    tree:
      failure_is_success:
        name: GapReLooks
        child:
          repeat:
            name: EveryGap
            num_success: -1
            child:
              sequence:
                name: GapReLook
                memory: true
                children:
                  - NextGap:
                      name: NextGap
                      ports: {book: "{book}", tracks: "{tracks}", row: "{row}", spacing: "${row_spacing}", gap_factor: "${gap_factor}", expected_vines: "${expected_vines}", enabled: "${gap_relook}", max_looks: "${relook_max}", offset_d: "${offset_d}", expected: "{gap}", goal: "{gap_goal}"}
                  - failure_is_success:
                      name: WalkedOrNot
                      child:
                        NavigateTo: {name: WalkToGap, ports: {goal: "{gap_goal}", timeout: "${nav_timeout}"}}
                  - failure_is_success:
                      name: RealignedOrNot
                      child:
                        RealignTracks: {name: RealignTracks, ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", filter: "{filter}"}}
                  - repeat:
                      name: LookAtGap
                      num_success: ${relook_frames}
                      child:
                        failure_is_success:
                          name: OneFrame
                          child:
                            sequence:
                              name: DetectRelaxed
                              memory: true
                              children:
                                - DetectTrunks:
                                    name: DetectRelaxed
                                    ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", timeout: "${detect_timeout}", relaxed: true, detections: "{detections}"}
                                - FilterDetections:
                                    name: FilterGap
                                    ports: {detections: "{detections}", filter: "{filter}", tracks: "{tracks}"}
                  - failure_is_success:
                      name: VisitIfFound
                      child:
                        sequence:
                          name: FoundInGap
                          memory: true
                          children:
                            - SelectGapVine: {name: SelectGapVine, ports: {expected: "{gap}", tracks: "{tracks}", book: "{book}", radius: "${relook_radius}", same_vine_radius: "${same_vine_radius}", vine: "{vine}"}}
                            - selector:
                                name: VisitGapVine
                                memory: true
                                children:
                                  - subtree: {id: approach_and_prune, name: VisitGap, ports: {vine: "{vine}", row: "{row}", book: "{book}", filter: "{filter}", stride: "{stride}"}}
                                  - MarkVine: {name: SkipGapVine, ports: {vine: "{vine}", book: "{book}", status: skipped, reason: unreachable}}
