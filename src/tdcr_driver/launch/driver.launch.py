"""Launch the rig's driver node (a lifecycle node that configures and activates itself
unless ``autostart:=false``) with config/driver.yaml.

    ros2 launch tdcr_driver driver.launch.py port:=/dev/ttyACM0
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode


def generate_launch_description():
    config = os.path.join(get_package_share_directory('tdcr_driver'), 'config', 'driver.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('port', default_value='/dev/ttyACM0',
                              description='serial_for_url URL of the Arduino'),
        DeclareLaunchArgument('amplifier', default_value='adc', description='adc or pmx'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='configure and activate by itself'),
        LifecycleNode(
            package='tdcr_driver', executable='driver_node', name='driver', namespace='tdcr',
            output='screen',
            parameters=[config, {'port': LaunchConfiguration('port'),
                                 'amplifier': LaunchConfiguration('amplifier'),
                                 'autostart': LaunchConfiguration('autostart')}],
        ),
    ])
