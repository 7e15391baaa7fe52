"""Start the rig simulator in /tdcr (substitutes for the driver node and the rig).

    ros2 launch tdcr_driver simulator.launch.py [params_file:=/path/to/simulator.yaml]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('tdcr_driver'), 'config',
                                  'simulator.yaml')
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameters of the simulator node (YAML)'),
        Node(
            package='tdcr_driver',
            executable='simulator_node',
            namespace='tdcr',
            name='simulator',
            parameters=[params_file],
            output='screen',
        ),
    ])
