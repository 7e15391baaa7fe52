"""Start the TDCR model node in /tdcr with the 2-disk prototype's parameters.

    ros2 launch tdcr_model model.launch.py [params_file:=/path/to/model.yaml]

The node (package, executable, name, parameter file) is the one of the stack's graph
description, ``tdcr_model.graph.NODES['model']``.
"""

from tdcr_model.graph import single_node_launch


def generate_launch_description():
    return single_node_launch('model')
