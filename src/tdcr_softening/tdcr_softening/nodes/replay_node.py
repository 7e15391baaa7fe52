"""Replay a rosbag2 folder into the graph: ``tdcr_replay BAG [--rate X] [--topics T ...]``.

Every recorded topic gets a publisher with the QoS it was recorded with (best effort for
sensor streams, transient local for the parameter snapshot) and its serialized messages are
published as recorded (``publisher.publish(raw_bytes)``: the bytes, so header stamps are the
recorded ones), spaced by their receive times divided by ``--rate``. Before the first message
the replay waits up to ``--wait-s`` for every publisher to be matched by a subscriber.
Ctrl-C or SIGTERM stops it. ``/parameter_events`` is not replayed unless named in ``--topics``
(those events belong to the recorded nodes, not to the replaying one).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from tdcr_model.ros_convert import message_class

from ..bag import RecordingError, bag_topics, iter_raw
from .recorder_node import to_rclpy_qos

NOT_REPLAYED_BY_DEFAULT = ('/parameter_events', '/rosout')
#: Longest single sleep while waiting for the next message (s): keeps Ctrl-C/SIGTERM prompt.
SLEEP_SLICE_S = 0.05


class Replayer:
    """Publishes one bag's messages with the recorded timing through ``node``."""

    def __init__(self, node: Node, bag: Path, topics: list[str] | None = None):
        self.node = node
        self.bag = Path(bag)
        recorded = bag_topics(self.bag)
        if topics:
            unknown = sorted(set(topics) - {t.name for t in recorded})
            if unknown:
                raise RecordingError(f'--topics: not in the bag: {", ".join(unknown)}')
            chosen = [t for t in recorded if t.name in set(topics)]
        else:
            chosen = [t for t in recorded if t.name not in NOT_REPLAYED_BY_DEFAULT]
        self.publishers = {}
        for t in chosen:
            try:
                cls = message_class(t.msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                node.get_logger().warn(f'not replaying {t.name}: type {t.msgtype}: {exc}')
                continue
            self.publishers[t.name] = node.create_publisher(cls, t.name, to_rclpy_qos(t.qos))
        self.sent = dict.fromkeys(self.publishers, 0)

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """True once every publisher has at least one matched subscription."""
        deadline = time.monotonic() + timeout_s
        while rclpy.ok(context=self.node.context):
            if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(SLEEP_SLICE_S)
        return False

    def run(self, rate: float = 1.0) -> float:
        """Publish everything; returns the wall time taken (s)."""
        if not rate > 0.0:
            raise ValueError(f'rate must be > 0, got {rate!r}')
        start_wall = start_bag = None
        for topic, stamp_ns, data in iter_raw(self.bag, self.publishers):
            if start_bag is None:  # the clock starts with the first message, not the file
                start_wall, start_bag = time.monotonic(), stamp_ns
            target = start_wall + (stamp_ns - start_bag) * 1e-9 / rate
            while (delay := target - time.monotonic()) > 0.0:
                if not rclpy.ok(context=self.node.context):
                    return time.monotonic() - start_wall
                time.sleep(min(delay, SLEEP_SLICE_S))
            if not rclpy.ok(context=self.node.context):
                break
            self.publishers[topic].publish(data)
            self.sent[topic] += 1
        return 0.0 if start_wall is None else time.monotonic() - start_wall

    def flush(self, timeout_s: float = 2.0) -> bool:
        """Wait until reliable subscribers acknowledged everything (before the process ends
        and its DDS writers go away); True if all did within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        ok = True
        for pub in self.publishers.values():
            left = max(0.0, deadline - time.monotonic())
            ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        return ok


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='tdcr_replay', description='Publish a rosbag2 folder back into the graph.')
    parser.add_argument('bag', type=Path, help='rosbag2 folder (with metadata.yaml)')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='playback speed factor (default 1.0: recorded timing)')
    parser.add_argument('--topics', nargs='+', default=None,
                        help='replay only these topics (default: all but /parameter_events)')
    parser.add_argument('--wait-s', type=float, default=1.0,
                        help='wait up to this long for subscribers before starting (s)')
    options = parser.parse_args(argv)
    if not options.rate > 0.0:
        parser.error(f'--rate must be > 0, got {options.rate}')
    if options.wait_s < 0.0:
        parser.error(f'--wait-s must be >= 0, got {options.wait_s}')
    return options


def main(args=None) -> None:
    argv = sys.argv if args is None else args
    options = parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = rclpy.create_node('replay', namespace='tdcr')
    try:
        replayer = Replayer(node, options.bag, options.topics)
        matched = replayer.wait_for_subscribers(options.wait_s)
        node.get_logger().info(f'replaying {options.bag} at {options.rate}x '
                               f'({len(replayer.publishers)} topics'
                               f'{"" if matched else ", not all subscribed yet"})')
        took = replayer.run(options.rate)
        if rclpy.ok(context=node.context):
            replayer.flush()
        print(f'tdcr_replay: {sum(replayer.sent.values())} messages on '
              f'{len(replayer.sent)} topics in {took:.2f} s', flush=True)
    except RecordingError as exc:
        print(f'tdcr_replay: {exc}', file=sys.stderr)
        raise SystemExit(2) from None
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # otherwise SIGTERM shut the context down during a publish: a clean stop
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':  # pragma: no cover
    main()
