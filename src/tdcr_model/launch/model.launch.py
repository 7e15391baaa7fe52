"""Start the TDCR model node in /tdcr with the 2-disk prototype's parameters.

    ros2 launch tdcr_model model.launch.py [params_file:=/path/to/model.yaml]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('tdcr_model'), 'config',
                                  'model.yaml')
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameters of the model node (YAML)'),
        Node(
            package='tdcr_model',
            executable='model_node',
            namespace='tdcr',
            name='model',
            parameters=[params_file],
            output='screen',
        ),
    ])
