"""The simulated rig: simulator, tension controller, model, softening node, recorder, RViz.

    ros2 launch tdcr_softening sim.launch.py [rviz:=false] [record:=false]

The nodes, their parameter files and the shared stability limit are the stack's graph
description, ``tdcr_model.graph.rig_graph('simulator')`` (the graph ``tdcr_rig`` starts).
"""

from tdcr_model.graph import rig_launch


def generate_launch_description():
    return rig_launch('simulator')
