"""Launch the vinum mission executive on a robot: `ros2 launch vinum_bt vinum.launch.py robot:=hyqreal`.

Arguments: ``robot`` (hyqreal | aliengo: picks config/ros2/<robot>.yaml and the robot
profile), ``tree`` (a tree name or file), ``namespace`` (one executive per robot),
``params_file`` (another interface file), ``use_sim_time``.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def _executive(context, *args, **kwargs):
    robot = LaunchConfiguration("robot").perform(context)
    params = LaunchConfiguration("params_file").perform(context) or robot
    from vinum_bt.resources import config_path

    params_path = str(config_path("ros2", params))
    return [
        Node(
            package="vinum_bt",
            executable="vinum",
            name="vinum",
            namespace=LaunchConfiguration("namespace"),
            output="screen",
            arguments=["run", LaunchConfiguration("tree").perform(context), "--robot", "ros2", "--profile", robot, "--ros-params", params_path],
            parameters=[params_path, {"use_sim_time": LaunchConfiguration("use_sim_time")}],
        )
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument("robot", default_value="hyqreal", description="hyqreal or aliengo"),
            DeclareLaunchArgument("tree", default_value="vineyard_row", description="mission tree name or file"),
            DeclareLaunchArgument("namespace", default_value="", description="robot namespace"),
            DeclareLaunchArgument("params_file", default_value="", description="ROS 2 interface file (default: config/ros2/<robot>.yaml)"),
            DeclareLaunchArgument("use_sim_time", default_value="false"),
            OpaqueFunction(function=_executive),
        ]
    )
