"""Pure geometry of the paper's higher-level control (numpy only).

One concept per module, in the order the mission uses them:

* :mod:`~vinum_bt.geometry.clustering` - the rolling-average clustering filter
  (Algorithm 1, eq. 1) on a spatial hash grid, with stable vine ids;
  :mod:`~vinum_bt.geometry.paper_clustering` keeps a direct transcription of the
  paper's linear scan, the baseline of ``benchmarks/geometry_filter.py``.
* :mod:`~vinum_bt.geometry.linefit` - total least squares lines and the small
  vector helpers every row fit shares.
* :mod:`~vinum_bt.geometry.row_determinant` - the paper's row line: candidate lines
  by the determinant test (eq. 2) and the A/B/C rule.
* :mod:`~vinum_bt.geometry.row_ransac` - the robust row fit: RANSAC then total
  least squares, both sides of the row, the centre line and heading.
* :mod:`~vinum_bt.geometry.rowfit` - one entry point choosing either method, and
  the update of a known row as more trunks are confirmed.
* :mod:`~vinum_bt.geometry.approach` - the approach pose at the parallel offset *d*,
  placing the arm base (not the body centre) beside the trunk.
* :mod:`~vinum_bt.geometry.next_vine` - the next vine ahead along the row, and the
  look-ahead pose walked before the row is declared complete.
* :mod:`~vinum_bt.geometry.vine_book` - the per-vine book of what was handled.

Nothing here imports py_trees, rclpy or pybullet; every function is deterministic
for a given input (RANSAC takes an explicit seed).
"""
