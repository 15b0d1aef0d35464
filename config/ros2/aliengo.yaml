# ROS 2 interface of the lab's Unitree Aliengo with an Intel RealSense D435.
#
# This is a ROS 2 parameters file: `--ros-args --params-file config/ros2/aliengo.yaml`
# sets every value as a parameter of the vinum node (in any namespace, hence "/**"),
# and each one can be overridden with `-p name:=value` (nested keys joined by ".").
# All names are relative, so `--ros-args -r __ns:=/aliengo` runs one executive per robot.
# QoS profiles: sensor_data (best effort, volatile), reliable, latched (transient local).
/**:
  ros__parameters:
    robot: aliengo
    frames:
      map: map
      odom: odom
      base: base_link
      camera: camera_color_optical_frame
    camera:
      model: d435
      colour_topic: camera/color/image_raw
      colour_encoding: rgb8
      depth_topic: camera/aligned_depth_to_color/image_raw
      depth_encoding: 16UC1          # millimetres, 0 = no return
      info_topic: camera/color/camera_info
      qos: reliable                  # sensor_data (best effort) lost half to 88% of the frames in docs/ros2.md's benchmark
      sync_slop: 0.03                # seconds between colour and depth stamps
    tf_topic: tf
    tf_static_topic: tf_static
    odom_topic: odom
    odom_qos: reliable
    navigation:
      action: navigate_to_pose
      goal_topic: ""                  # e.g. goal_pose: publish PoseStamped goals instead of the action
      behavior_tree: ""               # "" = the Nav2 default tree
      arrive_tolerance: 0.15          # goal-topic mode: metres from the goal that count as arrived
      server_timeout: 5.0
    prune:
      action: prune_vine
      server_timeout: 5.0
    operator:
      pause_service: pause
      pause_topic: pause
      estop_topic: estop
    tree_status_topic: tree_status
    qos_depth: 10
