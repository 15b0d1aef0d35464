"""Run missions on a ROS 2 (Jazzy) robot, and read and write rosbag2 recordings.

* :mod:`~vinum_bt.robot.ros2.mapping`: pure message <-> numpy/mission-type functions,
* :mod:`~vinum_bt.robot.ros2.tf`: a pure tf buffer (frame chains at a stamp),
* :mod:`~vinum_bt.robot.ros2.types`: the Jazzy typestore with Nav2's NavigateToPose,
  our PruneVine action and std_srvs/SetBool, for working without ROS,
* :mod:`~vinum_bt.robot.ros2.config`: the per-robot topics/encodings/QoS file,
* :mod:`~vinum_bt.robot.ros2.adapter`: the rclpy robot port (imports rclpy lazily),
* :mod:`~vinum_bt.robot.ros2.record`: the MCAP trial recorder,
* :mod:`~vinum_bt.robot.ros2.simbag`: the simulator -> rosbag2 writer.

Nothing here imports rclpy at import time; only ``make_ros2_robot`` does.
"""
