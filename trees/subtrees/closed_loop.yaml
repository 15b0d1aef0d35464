# Arriving at a vine: walk to the approach goal, open loop (the paper) or closed loop.
# Closed loop (docs/accuracy.md): sight the target trunk and its landmarks from where
# the robot stands, walk to the goal recomputed from that sighting (aimed through the
# controller's stopping band), then measure the arm-base residual through the
# landmarks and step sideways until it is under `residual_tolerance` (at most
# `correction_tries` steps). With no landmark beyond the target (a row's end) and the
# target far, SightVine first walks to a staging pose that still sees it (`stage`) and
# sights it there, so only a short last leg is open loop. With `closed_loop: false` SightVine and CorrectArrival do
# nothing and this is the paper's walk: retry(nav_attempts){NavigateTo}.
# Used by approach_and_prune.yaml; the final residual is a `residual` event.
params:
  closed_loop: false          # true: sight, walk, measure and correct; false: the paper's open loop
  residual_tolerance: 0.03    # arm-base residual (m) accepted without a corrective step
  correction_tries: 3         # corrective steps at most per vine
  sight_frames: 2             # frames per sighting / per residual measurement
  sight_range: 3.0            # objects farther than this (m) are not used as landmarks
  stage: true                 # closed loop, no landmark beyond a far target: sight it again from a staging pose first
  tangent_window: 0.0         # > 0: the approach heading from the row's confirmed vines this far (m) either side of the target (1.7 against jitter, docs/accuracy.md); 0: the objects in view only
subtrees:
  arrive:
    tree:
      sequence:
        name: Arrive
        memory: true
        children:
          - SightVine:
              name: SightVine
              ports: {enabled: "${closed_loop}", vine: "{vine}", row: "{row}", approach: "{approach}", frames: "${sight_frames}", max_range: "${sight_range}", segmenter: "${segmenter}", trunk_point: "${trunk_point}", stage: "${stage}", filter: "{filter}", tangent_window: "${tangent_window}", sighting: "{sighting}", goal: "{goal}"}
          - retry:
              name: Reach
              num_failures: ${nav_attempts}
              child:
                NavigateTo: {name: GoToVine, ports: {goal: "{goal}", timeout: "${nav_timeout}", vine: "{vine}"}}
          - CorrectArrival:
              name: CorrectArrival
              ports: {enabled: "${closed_loop}", vine: "{vine}", approach: "{approach}", sighting: "{sighting}", tolerance: "${residual_tolerance}", max_tries: "${correction_tries}", frames: "${sight_frames}", max_range: "${sight_range}", segmenter: "${segmenter}", trunk_point: "${trunk_point}", filter: "{filter}", residual: "{residual}"}
