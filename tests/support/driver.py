"""Helpers of the driver tests (tests/tdcr_driver, tests/graph): the driver node in its own
process against the fakes, and a ROS client in this process that records what it publishes."""

from __future__ import annotations

import subprocess
import threading
import time
from dataclasses import dataclass, field

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from support import waiting as support_waiting
from support.processes import config, start_node

CONFIG = config("tdcr_driver", "driver.yaml")
TIMEOUT_S = 20.0   # generous: discovery and start-up on a loaded 2-core machine


@dataclass
class Received:
    time_s: float            # time.monotonic() at reception
    msg: object


@dataclass
class Recorder:
    tensions: list[Received] = field(default_factory=list)
    diagnostics: list[Received] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def tensions_since(self, t_s: float) -> list[Received]:
        with self.lock:
            return [r for r in self.tensions if r.time_s >= t_s]

    def diagnostics_since(self, t_s: float) -> list[Received]:
        with self.lock:
            return [r for r in self.diagnostics if r.time_s >= t_s]

    def last_diagnostic(self) -> DiagnosticStatus | None:
        with self.lock:
            return self.diagnostics[-1].msg.status[0] if self.diagnostics else None


def diag_value(status: DiagnosticStatus, key: str) -> str:
    for kv in status.values:
        if kv.key == key:
            return kv.value
    raise KeyError(key)


def start_driver(port: str, *params: str) -> subprocess.Popen:
    """``driver_node`` with config/driver.yaml, ``port`` and extra ``name:=value`` params
    (stop it with :func:`support.processes.stop`)."""
    return start_node("driver_node", "--params-file", str(CONFIG), "-p", f"port:={port}",
                      *[a for prm in params for a in ("-p", prm)])


class RosClient:
    """A node in this process, spun in a thread: records tendon_tensions and /diagnostics,
    publishes motor_commands, calls the lifecycle and tare services."""

    def __init__(self, context, name: str):
        self.node = rclpy.create_node(name, context=context)
        self.rec = Recorder()
        self.node.create_subscription(JointState, "/tdcr/tendon_tensions", self._on_tensions,
                                      qos_profile_sensor_data)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag,
                                      QoSProfile(depth=50))
        self.pub = self.node.create_publisher(Float64MultiArray, "/tdcr/motor_commands",
                                              QoSProfile(depth=10))
        self.change_state = self.node.create_client(ChangeState, "/tdcr/driver/change_state")
        self.get_state = self.node.create_client(GetState, "/tdcr/driver/get_state")
        self.tare = self.node.create_client(Trigger, "/tdcr/driver/tare")
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._stop = threading.Event()
        self._thread.start()
        self._streaming: threading.Thread | None = None
        self._stream_stop = threading.Event()
        self.last_command_sent_s = -1.0

    def _spin(self):
        while not self._stop.is_set() and self.executor.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_tensions(self, msg):
        with self.rec.lock:
            self.rec.tensions.append(Received(time.monotonic(), msg))

    def _on_diag(self, msg):
        if msg.status and msg.status[0].name.startswith("/tdcr/driver"):
            with self.rec.lock:
                self.rec.diagnostics.append(Received(time.monotonic(), msg))

    def send(self, d1: float, d2: float) -> None:
        self.pub.publish(Float64MultiArray(data=[float(d1), float(d2)]))
        self.last_command_sent_s = time.monotonic()

    def stream(self, d1: float, d2: float, rate_hz: float = 50.0) -> None:
        """Publish [d1, d2] at rate_hz in a thread until stop_stream()."""
        self.stop_stream()
        self._stream_stop.clear()

        def run():
            while not self._stream_stop.wait(1.0 / rate_hz):
                self.send(d1, d2)
        self._streaming = threading.Thread(target=run, daemon=True)
        self._streaming.start()

    def stop_stream(self) -> None:
        if self._streaming is not None:
            self._stream_stop.set()
            self._streaming.join(timeout=5.0)
            self._streaming = None

    def call(self, client, request, timeout_s: float = TIMEOUT_S):
        assert client.wait_for_service(timeout_sec=timeout_s), f"{client.srv_name} missing"
        future = client.call_async(request)
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done(), f"{client.srv_name} did not answer"
        return future.result()

    def close(self) -> None:
        self.stop_stream()
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()


def wait_until(predicate, timeout_s: float = TIMEOUT_S, period_s: float = 0.01):
    """Poll until predicate() is truthy; return its value (falsy after the timeout)."""
    return support_waiting.wait_until(predicate, timeout_s, period_s)
