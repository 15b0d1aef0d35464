# The gap re-look (docs/mission.md): before the row is declared complete, every gap where
# the row's spacing expects a vine (longer than gap_factor spacings between the vines
# handled, or short of expected_vines at the row's end) is looked at again from a pose
# that sees it, with relaxed detection thresholds (only a tight cluster of detections there counts); a vine found there is visited like any
# other, one still not found stays a gap (RowComplete records it suspected missing).
# end_look, the same look one spacing past the last vine handled, runs in row_mission.yaml
# when no vine is left ahead, before the look-ahead walk.
# Used by row_mission.yaml's EndRow; behaviours/gap_relook.py holds its leaves.
imports:
  - approach_and_prune.yaml
params:
  gap_relook: true         # look at gaps again before the row is declared complete; false: straight to RowComplete
  relook_frames: 5         # frames looked at at each gap (relaxed thresholds; one without detections still counts); a vine needs hits > min_hits
  relook_spread: 0.04      # ... standing this close (RMS m) to their mean: a trunk holds still, fog and shadow wander
  relook_max: 4            # gaps looked at again per row at most
  relook_radius: 0.3       # a vine this close (m) to the expected position fills the gap (no farther than the clustering window, narrowed to the spacing)
  end_look: true           # no vine left ahead: look one spacing past the last vine handled (relaxed) before the look-ahead walk
  end_look_max: 50         # end looks per row at most (each one that finds a vine leads to the next)
subtrees:
  end_look:
    # no vine left ahead: look one spacing past the last vine handled, with relaxed thresholds, before the look-ahead walk
    tree:
      sequence:
        name: EndLook
        memory: true
        children:
          - NextGap:
              name: PastTheEnd
              ports: {book: "{book}", tracks: "{tracks}", row: "{row}", spacing: "${row_spacing}", enabled: "${end_look}", row_end: true, max_looks: "${end_look_max}", offset_d: "${offset_d}", expected: "{gap}", goal: "{gap_goal}"}
          - failure_is_success:
              name: WalkedOrNot
              child:
                NavigateTo: {name: WalkToEnd, ports: {goal: "{gap_goal}", timeout: "${nav_timeout}"}}
          - RelaxedLook: {name: LookPastTheEnd, ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", expected: "{gap}", filter: "{filter}", frames: "${relook_frames}", radius: "${relook_radius}", max_spread: "${relook_spread}", tracks: "{tracks}"}}
          - SelectGapVine: {name: SelectEndVine, ports: {expected: "{gap}", tracks: "{tracks}", book: "{book}", row: "{row}", radius: "${relook_radius}", filter: "{filter}", same_vine_radius: "${same_vine_radius}", same_vine_fraction: "${same_vine_fraction}", spacing: "${row_spacing}", vine: "{vine}"}}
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
                        RealignTracks: {name: RealignTracks, ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", filter: "{filter}", expected: "{gap}", expected_after: "{gap}", stride: "{stride}", aligned_at: "{aligned_at}", realigned_at: "{aligned_at}"}}
                  - RelaxedLook: {name: LookAtGap, ports: {segmenter: "${segmenter}", trunk_point: "${trunk_point}", expected: "{gap}", filter: "{filter}", frames: "${relook_frames}", radius: "${relook_radius}", max_spread: "${relook_spread}", tracks: "{tracks}"}}
                  - failure_is_success:
                      name: VisitIfFound
                      child:
                        sequence:
                          name: FoundInGap
                          memory: true
                          children:
                            - SelectGapVine: {name: SelectGapVine, ports: {expected: "{gap}", tracks: "{tracks}", book: "{book}", row: "{row}", radius: "${relook_radius}", filter: "{filter}", same_vine_radius: "${same_vine_radius}", same_vine_fraction: "${same_vine_fraction}", spacing: "${row_spacing}", vine: "{vine}"}}
                            - selector:
                                name: VisitGapVine
                                memory: true
                                children:
                                  - subtree: {id: approach_and_prune, name: VisitGap, ports: {vine: "{vine}", row: "{row}", book: "{book}", filter: "{filter}", stride: "{stride}", aligned_at: "{aligned_at}"}}
                                  - MarkVine: {name: SkipGapVine, ports: {vine: "{vine}", book: "{book}", status: skipped, reason: unreachable}}
