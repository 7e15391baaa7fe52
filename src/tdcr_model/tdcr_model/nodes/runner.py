"""Running a node until Ctrl-C / SIGTERM: the one ``main()`` every node of the stack shares."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

__all__ = ["spin", "spin_node"]


def spin(node, on_stop: Callable[[], None] | None = None, executor=None) -> None:
    """Spin ``node`` until Ctrl-C or SIGTERM, then ``on_stop()`` (e.g. close a bag, release
    the hardware), destroy the node and shut rclpy down. ``executor`` defaults to a
    single-threaded one (rclpy's multi-threaded executor costs ~0.4 ms per service call
    here)."""
    executor = executor or SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
        # SIGTERM shut the context down while a callback was using it (a graph query, a
        # publish): the same clean stop
    finally:
        if on_stop is not None:
            on_stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def spin_node(node_factory, args=None) -> None:
    """``rclpy.init``, build the node and :func:`spin` it."""
    rclpy.init(args=args)
    spin(node_factory())
