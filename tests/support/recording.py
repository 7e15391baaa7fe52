"""The recorder tests' stand-in publisher and counting subscribers (processes:
:mod:`support.processes`)."""

from __future__ import annotations

import threading
import time
from collections import defaultdict
from pathlib import Path

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

HERE = Path(__file__).resolve().parent
PUBLISHER_SCRIPT = HERE / 'recording_publisher.py'

# the recorder's subscription QoS (its parameters history_depth / sensor_history_depth)
SENSOR_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE_QOS = QoSProfile(depth=1000)
LATCHED_QOS = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def sequence_number(topic: str, msg) -> int:
    """The sequence number recording_publisher.py put into a message."""
    if topic == '/tdcr/motor_commands':
        return int(msg.data[0])
    return int(msg.header.frame_id)


class Counter:
    """Subscriptions in this process counting what arrives per topic (a spinning thread)."""

    def __init__(self, context, name: str, topics: dict[str, tuple[type, QoSProfile]]):
        import rclpy

        self.node = rclpy.create_node(name, context=context)
        self.received: dict[str, list[tuple[float, object]]] = defaultdict(list)
        self._lock = threading.Lock()
        for topic, (cls, qos) in topics.items():
            self.node.create_subscription(cls, topic, self._callback(topic), qos)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _callback(self, topic):
        def on_message(msg):
            with self._lock:
                self.received[topic].append((time.monotonic(), msg))
        return on_message

    def count(self, topic: str) -> int:
        with self._lock:
            return len(self.received[topic])

    def messages(self, topic: str) -> list:
        with self._lock:
            return [m for _, m in self.received[topic]]

    def times(self, topic: str) -> list[float]:
        with self._lock:
            return [t for t, _ in self.received[topic]]

    def wait_for(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.05)
        return predicate()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=2.0)
        self.node.destroy_node()
