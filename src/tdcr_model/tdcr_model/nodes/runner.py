"""Running a node until Ctrl-C / SIGTERM: the one ``main()`` every node of the stack shares."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def spin_node(node_factory, args=None) -> None:
    """``rclpy.init``, build the node, spin it single-threaded (rclpy's multi-threaded executor
    costs ~0.4 ms per service call here), and shut down cleanly on Ctrl-C or SIGTERM."""
    rclpy.init(args=args)
    node = node_factory()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
