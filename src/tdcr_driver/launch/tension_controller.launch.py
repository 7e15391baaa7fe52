"""Start the PI tension controller in /tdcr (talks to the driver or the simulator).

    ros2 launch tdcr_driver tension_controller.launch.py \
        [params_file:=/path/to/tension_controller.yaml]

The node is the one of the stack's graph description,
``tdcr_model.graph.NODES['tension_controller']``.
"""

from tdcr_model.graph import single_node_launch


def generate_launch_description():
    return single_node_launch('tension_controller')
