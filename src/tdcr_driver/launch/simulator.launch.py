"""Start the rig simulator in /tdcr (substitutes for the driver node and the rig).

    ros2 launch tdcr_driver simulator.launch.py [params_file:=/path/to/simulator.yaml]

The node is the one of the stack's graph description, ``tdcr_model.graph.NODES['simulator']``.
"""

from tdcr_model.graph import single_node_launch


def generate_launch_description():
    return single_node_launch('simulator')
