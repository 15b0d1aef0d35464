"""The leaf behaviours of vinum_bt missions.

Each module holds the leaves of one mission stage. Every leaf is a py_trees
``PortsMixin`` behaviour: importing this package registers them all in the behaviour
catalogue under their class names. Leaves are thin: read ports, call a pure function
from :mod:`vinum_bt.geometry` or :mod:`vinum_bt.perception`, write ports, and talk to
the robot only through the injected :class:`vinum_bt.runner.context.MissionContext`.
"""
