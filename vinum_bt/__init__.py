"""vinum_bt: a behaviour-tree mission executive for quadrupeds that prune vineyards.

It implements the navigation architecture of Milburn et al., "Computer-Vision Based
Real Time Waypoint Generation for Autonomous Vineyard Navigation with Quadruped
Robots" (VINUM project) as a YAML-authored py_trees behaviour tree. See README.md
and ARCHITECTURE.md.
"""

__version__ = "0.1.0"
