# The paper's mission (section III, "Higher Level Control") as a behaviour tree: find
# the row, fit its line, then visit every vine at the parallel offset d and pause for
# pruning, re-detecting after each, skipping (and recording) any vine that cannot be
# reached, until no vine is left even after a look-ahead. See docs/mission.md for the
# mapping from the paper's state machine and every param.
name: vineyard_row
description: Walk a vineyard row and stop beside every vine for the pruning arm.
imports:
  - subtrees/row_mission.yaml
params:
  segmenter: bark
  row_method: determinant
  closed_loop: false      # true: closed-loop arrival (trees/subtrees/closed_loop.yaml, docs/accuracy.md); false: the paper's open loop
tree:
  subtree: {id: row_mission, name: VineyardRow}
