# ROS 2 interface of the lab's IIT HyQReal with a Stereolabs ZED 2.
#
# This is a ROS 2 parameters file: `--ros-args --params-file config/ros2/hyqreal.yaml`
# sets every value as a parameter of the vinum node (in any namespace, hence "/**"),
# and each one can be overridden with `-p name:=value` (nested keys joined by ".").
# All names are relative, so `--ros-args -r __ns:=/hyqreal` runs one executive per robot.
# QoS profiles: sensor_data (best effort, volatile), reliable, latched (transient local).
/**:
  ros__parameters:
    robot: hyqreal
    frames:
      map: map
      odom: odom
      base: base_link
      camera: zed_left_camera_optical_frame
    camera:
      model: zed2
      colour_topic: zed/zed_node/left/image_rect_color
      colour_encoding: bgra8
      depth_topic: zed/zed_node/depth/depth_registered
      depth_encoding: 32FC1          # metres, NaN = no return
      info_topic: zed/zed_node/left/camera_info
      qos: reliable                  # sensor_data (best effort) lost half to 88% of the frames in docs/ros2.md's benchmark
      sync_slop: 0.05                # seconds between colour and depth stamps
    tf_topic: tf
    tf_static_topic: tf_static
    odom_topic: odom
    odom_qos: reliable
    navigation:
      action: navigate_to_pose
      goal_topic: ""                  # e.g. goal_pose: publish PoseStamped goals instead of the action
      behavior_tree: ""               # "" = the Nav2 default tree
      arrive_tolerance: 0.20          # goal-topic mode: metres from the goal that count as arrived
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
