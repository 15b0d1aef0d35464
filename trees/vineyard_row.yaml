# The paper's mission (section III, "Higher Level Control") as a behaviour tree: find
# the row, fit its line, then visit every vine at the parallel offset d and pause for
# pruning, re-detecting after each, skipping (and recording) any vine that cannot be
# reached, until no vine is left even after a look-ahead. See docs/mission.md for the
# mapping from the paper's state machine and every param.
#
# The defaults are our method (docs/accuracy.md): closed-loop arrival, the robust
# RANSAC row fit, the fog-robust bark segmenter and mask-based trunk points. The
# paper's own method is one switch away:
#   vinum run --set closed_loop=false --set row_method=determinant --set segmenter=bark --set trunk_point=center
name: vineyard_row
description: Walk a vineyard row and stop beside every vine for the pruning arm.
imports:
  - subtrees/row_mission.yaml
params:
  segmenter: bark_robust  # bark_robust (fog-faded bark too); bark: the plain bark colour
  row_method: ransac      # ransac (robust, both sides); determinant: the paper's eq. 2
  trunk_point: lower_band # lower_band (median depth over the mask's lower band); center: the paper's point
  closed_loop: true       # true: closed-loop arrival (trees/subtrees/closed_loop.yaml, docs/accuracy.md); false: the paper's open loop
tree:
  subtree: {id: row_mission, name: VineyardRow}
