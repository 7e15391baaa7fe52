"""Launch the rig's driver node (a lifecycle node that configures and activates itself
unless ``autostart:=false``) with config/driver.yaml.

    ros2 launch tdcr_driver driver.launch.py port:=/dev/ttyACM0 [amplifier:=pmx]

The node is the one of the stack's graph description, ``tdcr_model.graph.NODES['driver']``.
"""

from tdcr_model.graph import single_node_launch


def generate_launch_description():
    return single_node_launch('driver', {
        'port': ('/dev/ttyACM0', 'serial_for_url URL of the Arduino'),
        'amplifier': ('adc', 'adc or pmx'),
        'autostart': ('true', 'configure and activate by itself')})
