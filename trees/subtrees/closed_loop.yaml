# Arriving at a vine: walk to the approach goal, open loop (the paper) or closed loop.
# Closed loop (docs/accuracy.md): sight the target trunk and its landmarks from where
# the robot stands (SightVine writes the approach goal recomputed from that sighting,
# aimed through the controller's stopping band), walk there, then check the arm-base
# residual through the landmarks (CheckArrival) and take a corrective sideways step
# while it is above `residual_tolerance` (at most `correction_tries` steps, then one
# last check is accepted). With no landmark beyond the target (a row's end) and the
# target far, SightVine asks for a staging walk first (`stage`): to a pose that still
# sees the target, where it is sighted again, so only a short last leg is open loop;
# and when no landmark is seen after that leg, CheckArrival looks at the target itself
# (`look_at_target`): a turn on the spot that brings it into view, measured corrective
# steps while it is in view, a turn back (two of the `correction_tries` steps at least).
# Where SightVine already knows that nothing else will be in view after the walk (a
# row's last vine), the walk itself ends turned (`look_on_walk`): the look's own turn is saved.
# A vine not sighted before its walk (fog, a trunk out of view) is measured against the
# map instead (`track_landmarks`): its track is the target, the other tracks the landmarks.
# Frames that show no object at all (a fog patch fades the bark out of the window the
# segmenter learned in clear air) are looked at again with relaxed thresholds (`relax_blind`).
# Every motion is a NavigateTo of this file. With `closed_loop: false` SightVine and
# CheckArrival do nothing and this is the paper's walk: retry(nav_attempts){NavigateTo}.
# Used by approach_and_prune.yaml; the accepted residual is a `residual` event.
params:
  closed_loop: false          # true: sight, walk, measure and correct; false: the paper's open loop
  residual_tolerance: 0.03    # arm-base residual (m) accepted without a corrective step
  correction_tries: 3         # corrective steps at most per vine (at least 1; a large residual_tolerance turns them off)
  look_at_target: true        # closed loop, no landmark seen after the walk: turn to see the target itself, correct while it is in view, turn back (needs correction_tries >= 2)
  look_on_walk: true          # ... and where SightVine knows no landmark will be in view (a row's last vine), the walk itself ends turned: no turn of the look's own
  track_landmarks: true       # closed loop, a vine not sighted before its walk: measure the arrival against the map (its track the target, the other tracks the landmarks)
  relax_blind: true           # closed loop: a sighting or a measurement whose frames show no object at all looks again with relaxed thresholds
  blind_margin: 0.15          # ... only where an object is expected this far (rad) inside the camera's view and within sight_range (one at the edge is cut off and dropped)
  step_timeout: 15.0          # mission seconds for one corrective step
  sight_frames: 2             # frames per sighting / per residual measurement
  sight_range: 3.0            # objects farther than this (m) are not used as landmarks
  landmark_reach: 0.75        # ... unless none would stay in view after the walk: then those up to this much farther (m) too; 0 never
  stage: true                 # closed loop, no landmark beyond a far target: sight it again from a staging pose first
  learn_stride: true          # learn the odometry's stride-length bias from each walk's measured drift, and command the walks through it (vinum_bt/geometry/stride.py)
  tangent_window: 3.0         # the approach heading: the tangent of the row's confirmed vines this far (m) either side of the target (a line or parabola, docs/accuracy.md); 0: the objects in view only
subtrees:
  arrive:
    tree:
      sequence:
        name: Arrive
        memory: true
        children:
          - SightVine:
              name: SightVine
              ports: {enabled: "${closed_loop}", vine: "{vine}", row: "{row}", approach: "{approach}", frames: "${sight_frames}", max_range: "${sight_range}", landmark_reach: "${landmark_reach}", segmenter: "${segmenter}", trunk_point: "${trunk_point}", stage: "${stage}", filter: "{filter}", tangent_window: "${tangent_window}", sighting: "{sighting}", goal: "{goal}", stage_first: "{stage_first}", staging: "{staging}", corrections: "{corrections}", stride: "{stride}", relax_blind: "${relax_blind}", blind_margin: "${blind_margin}", look: "${look_at_target}", look_on_walk: "${look_on_walk}", tries: "${correction_tries}"}
          - selector:
              name: Stage
              memory: true
              children:
                - CheckValue: {name: NoStaging, ports: {value: "{stage_first}", expected: false}}
                - sequence:
                    name: StageAndSight
                    memory: true
                    children:
                      - failure_is_success:
                          name: StagingWalk
                          child:
                            NavigateTo: {name: GoToStaging, ports: {goal: "{staging}", timeout: "${nav_timeout}"}}
                      - SightVine:
                          name: SightAgain
                          ports: {enabled: "${closed_loop}", vine: "{vine}", row: "{row}", approach: "{approach}", frames: "${sight_frames}", max_range: "${sight_range}", landmark_reach: "${landmark_reach}", segmenter: "${segmenter}", trunk_point: "${trunk_point}", stage: false, filter: "{filter}", tangent_window: "${tangent_window}", sighting: "{sighting}", goal: "{goal}", stage_first: "{stage_first}", staging: "{staging}", corrections: "{corrections}", stride: "{stride}", relax_blind: "${relax_blind}", blind_margin: "${blind_margin}", look: "${look_at_target}", look_on_walk: "${look_on_walk}", tries: "${correction_tries}"}
          - retry:
              name: Reach
              num_failures: ${nav_attempts}
              child:
                NavigateTo: {name: GoToVine, ports: {goal: "{goal}", timeout: "${nav_timeout}", vine: "{vine}"}}
          - selector:
              name: Correct
              memory: true
              children:
                - retry:
                    name: CorrectionSteps
                    num_failures: ${correction_tries}
                    child:
                      selector:
                        name: AcceptOrStep
                        memory: true
                        children:
                          - CheckArrival:
                              name: CheckArrival
                              ports: {enabled: "${closed_loop}", vine: "{vine}", approach: "{approach}", sighting: "{sighting}", corrections: "{corrections}", tolerance: "${residual_tolerance}", frames: "${sight_frames}", max_range: "${sight_range}", segmenter: "${segmenter}", trunk_point: "${trunk_point}", filter: "{filter}", drift: "{drift}", step: "{step}", residual: "{residual}", last_drift: "{drift}", stride: "{stride}", learn_stride: "${learn_stride}", learned_stride: "{stride}", aligned_at: "{aligned_at}", look: "${look_at_target}", track_landmarks: "${track_landmarks}", relax_blind: "${relax_blind}", blind_margin: "${blind_margin}", tries: "${correction_tries}"}
                          - success_is_failure:
                              name: StepThenCheck
                              child:
                                NavigateTo: {name: CorrectiveStep, ports: {goal: "{step}", timeout: "${step_timeout}"}}
                - CheckArrival:
                    name: FinalCheck
                    ports: {enabled: "${closed_loop}", vine: "{vine}", approach: "{approach}", sighting: "{sighting}", corrections: "{corrections}", accept: true, frames: "${sight_frames}", max_range: "${sight_range}", segmenter: "${segmenter}", trunk_point: "${trunk_point}", filter: "{filter}", drift: "{drift}", step: "{step}", residual: "{residual}", last_drift: "{drift}", stride: "{stride}", learn_stride: "${learn_stride}", learned_stride: "{stride}", aligned_at: "{aligned_at}", look: "${look_at_target}", track_landmarks: "${track_landmarks}", relax_blind: "${relax_blind}", blind_margin: "${blind_margin}", tries: "${correction_tries}"}
