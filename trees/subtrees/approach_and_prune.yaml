# Visit one vine: compute the approach pose, walk there (with retries and a timeout on
# the mission clock), record the arrival, pause for pruning and record the outcome.
# Claims the vine in the ledger first (a vine done in an earlier run is refused), and
# asks the operator before pruning when autonomy is supervised (docs/field.md).
# Fails only when the vine cannot be reached; the caller then skips it (docs/mission.md).
imports:
  - closed_loop.yaml    # arrive: the walk to the vine, open or closed loop (param closed_loop)
params:
  offset_d: 0.0          # trunk -> arm base distance d (m); 0 uses the robot profile's
  nav_timeout: 60.0      # mission seconds per navigation attempt
  nav_attempts: 3        # navigation attempts per vine before it is skipped
  prune_timeout: 120.0   # mission seconds for one pruning cycle
  dwell: 0.0             # > 0: stand this long instead of running the arm (no prune action)
  prune_attempts: 2      # pruning cycles tried per vine before it is recorded failed
  autonomy: full         # full: prune at once; supervised: wait for the operator's confirm/skip
  confirm_timeout: 60.0  # working seconds to wait for the operator (0 waits forever)
  confirm_policy: skip   # no answer in time: skip the vine, or proceed
subtrees:
  approach_and_prune:
    tree:
      sequence:
        name: ApproachAndPrune
        memory: true
        children:
          - ClaimVine: {name: ClaimVine, ports: {vine: "{vine}", book: "{book}"}}
          - ComputeApproachPose:
              name: ApproachPose
              ports: {vine: "{vine}", row: "{row}", offset_d: "${offset_d}", approach: "{approach}", goal: "{goal}"}
          - subtree: {id: arrive, name: Arrive, ports: {vine: "{vine}", row: "{row}", approach: "{approach}", goal: "{goal}", filter: "{filter}", stride: "{stride}", aligned_at: "{aligned_at}"}}
          - MarkVine: {name: MarkReached, ports: {vine: "{vine}", book: "{book}", status: reached}}
          - selector:
              name: PruneOrRecord
              memory: true
              children:
                - sequence:
                    name: Prune
                    memory: true
                    children:
                      - AwaitConfirmation: {name: Confirm, ports: {vine: "{vine}", book: "{book}", autonomy: "${autonomy}", timeout: "${confirm_timeout}", on_timeout: "${confirm_policy}"}}
                      - retry:
                          name: PruneTries
                          num_failures: ${prune_attempts}
                          child:
                            PauseForPruning: {name: PauseForPruning, ports: {vine: "{vine}", timeout: "${prune_timeout}", dwell: "${dwell}"}}
                      - MarkVine: {name: MarkPruned, ports: {vine: "{vine}", book: "{book}", status: pruned}}
                - MarkVine: {name: MarkPruneFailed, ports: {vine: "{vine}", book: "{book}", status: failed, reason: pruning failed}}
