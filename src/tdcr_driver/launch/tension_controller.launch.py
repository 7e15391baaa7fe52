"""Start the PI tension controller in /tdcr (talks to the driver or the simulator).

    ros2 launch tdcr_driver tension_controller.launch.py \
        [params_file:=/path/to/tension_controller.yaml]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('tdcr_driver'), 'config',
                                  'tension_controller.yaml')
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameters of the tension controller (YAML)'),
        Node(
            package='tdcr_driver',
            executable='tension_controller',
            namespace='tdcr',
            name='tension_controller',
            parameters=[params_file],
            output='screen',
        ),
    ])
