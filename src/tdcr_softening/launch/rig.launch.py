"""The real rig: the driver (Arduino + force amplifier) instead of the simulator.

    ros2 launch tdcr_softening rig.launch.py port:=/dev/ttyACM0 [rviz:=false] [record:=false]

The nodes, their parameter files and the shared stability limit are the stack's graph
description, ``tdcr_model.graph.rig_graph('driver')`` (the graph ``tdcr_rig --rig`` starts).
"""

from tdcr_model.graph import rig_launch


def generate_launch_description():
    return rig_launch('driver')
