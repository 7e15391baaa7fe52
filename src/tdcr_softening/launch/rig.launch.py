"""The real rig: the driver (Arduino + force amplifier) instead of the simulator.

    ros2 launch tdcr_softening rig.launch.py port:=/dev/ttyACM0 [rviz:=false] [record:=false]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _config(package, name):
    return os.path.join(get_package_share_directory(package), 'config', name)


def generate_launch_description():
    rviz = LaunchConfiguration('rviz')
    record = LaunchConfiguration('record')
    port = LaunchConfiguration('port')
    return LaunchDescription([
        DeclareLaunchArgument('port', default_value='/dev/ttyACM0',
                              description='serial port of the Arduino (serial_for_url URL)'),
        DeclareLaunchArgument('rviz', default_value='true', description='start RViz'),
        DeclareLaunchArgument('record', default_value='true', description='record a bag'),
        Node(package='tdcr_driver', executable='driver_node', namespace='tdcr', name='driver',
             parameters=[_config('tdcr_driver', 'driver.yaml'), {'port': port}]),
        Node(package='tdcr_driver', executable='tension_controller', namespace='tdcr',
             name='tension_controller',
             parameters=[_config('tdcr_driver', 'tension_controller.yaml'),
                         _config('tdcr_softening', 'stability_limit.yaml')]),
        Node(package='tdcr_model', executable='model_node', namespace='tdcr', name='model',
             parameters=[_config('tdcr_model', 'model.yaml')]),
        Node(package='tdcr_softening', executable='softening_node', namespace='tdcr',
             name='softening', parameters=[_config('tdcr_softening', 'softening.yaml'),
                                           _config('tdcr_softening', 'stability_limit.yaml')]),
        Node(package='tdcr_softening', executable='tdcr_record', namespace='tdcr',
             name='recorder', condition=IfCondition(record)),
        Node(package='rviz2', executable='rviz2', name='rviz', condition=IfCondition(rviz),
             arguments=['-d', _config('tdcr_softening', 'tdcr.rviz')]),
    ])
