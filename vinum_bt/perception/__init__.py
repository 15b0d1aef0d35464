"""Grapevine perception: from an RGB-D frame to trunk positions in the map frame.

The paper's section III.B in small, pure pieces (numpy, OpenCV and torch only; never
py_trees, rclpy or pybullet):

* :mod:`~vinum_bt.perception.depth`: the *reliable depth* of Algorithm 2, a fast
  integral-image version and the paper's loop kept as the reference;
* :mod:`~vinum_bt.perception.deproject`: pixel + depth -> camera point -> map point;
* :mod:`~vinum_bt.perception.segmenter`: the :class:`Instance` type and the
  :class:`Segmenter` protocol every segmenter implements;
* :mod:`~vinum_bt.perception.colour` (HSV ranges) and
  :mod:`~vinum_bt.perception.maskrcnn` (torchvision Mask R-CNN) segmenters;
* :mod:`~vinum_bt.perception.trunk_point`: one trunk point per instance mask;
* :mod:`~vinum_bt.perception.pipeline`: :func:`make_detector` glues them into a
  :class:`TrunkDetector` and :class:`BackgroundDetector` runs it off the tick thread;
* :mod:`~vinum_bt.perception.coco`, :mod:`~vinum_bt.perception.train` and
  :mod:`~vinum_bt.perception.evaluate`: COCO data, training and COCO AP.

torch is imported only by the Mask R-CNN modules, so the colour path stays light.
"""
