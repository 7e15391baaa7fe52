"""Running the stack's graph (:mod:`tdcr_model.graph`) from a script, as ``tdcr_rig`` and
``tdcr_experiment`` do: one process per node (:class:`GraphProcesses`) or all nodes composed in
this process (:class:`OneProcessGraph`), and the script's own node on the graph
(:class:`GraphClient`: what it has seen, service calls, waiting for the controller).

Scripts set SIGTERM to raise KeyboardInterrupt (:func:`interrupt_on_sigterm`) and init rclpy
without its signal handlers, so a Ctrl-C or a SIGTERM leaves the context valid and the
emergency stop still reaches the controller before the graph is stopped.
"""

from __future__ import annotations

import importlib
import math
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from tdcr_driver.nodes.tension_controller_node import MODES
from tdcr_model.graph import NAMESPACE, NodeSpec, ros_arguments
from tdcr_model.ros_convert import angle_from_quaternion, tensions_from_joint_state
from tdcr_msgs_py.msg import SofteningState, StabilityMargin
from tdcr_msgs_py.srv import SetSofteningCommand

from ..experiment.protocol import tip_drift_m, tracking_settled

__all__ = ["MODE_FAULT", "MODE_RUNNING", "GraphClient", "GraphError", "GraphProcesses",
           "Live", "OneProcessGraph", "call_service", "find_executable",
           "interrupt_on_sigterm"]

#: The controller's ``~/state`` mode codes a script waits for.
MODE_RUNNING, MODE_FAULT = MODES["running"], MODES["fault"]
#: Time a node process has to stop after SIGINT before it is killed (s).
STOP_TIMEOUT_S = 10.0
#: Python's thread switch interval in one process (s): see :class:`OneProcessGraph`.
GIL_SWITCH_INTERVAL_S = 0.0005
#: Measured tensions and tip poses a :class:`GraphClient` keeps (s of history).
HISTORY_S = 10.0
#: Rates of the kept streams (Hz): tensions 100 Hz, tip 20 Hz (room for 200 Hz / 50 Hz).
TENSION_RATE_HZ, TIP_RATE_HZ = 200.0, 50.0
#: Period of the executor spins while a script waits (s).
SPIN_PERIOD_S = 0.02


class GraphError(RuntimeError):
    """The graph cannot be started or does not do what the script needs (the message says)."""


def interrupt_on_sigterm():
    """SIGTERM raises KeyboardInterrupt from now on (as Ctrl-C does); returns the old handler."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, interrupt)


# ---------------------------------------------------------------------------- processes
def find_executable(spec: NodeSpec) -> Path | None:
    """A node's executable: next to this Python (venv), on PATH, or where colcon installs it
    (``<prefix>/lib/<package>/<executable>``, found through the ament index)."""
    for candidate in (Path(sys.executable).parent / spec.executable,
                      shutil.which(spec.executable)):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    try:
        from ament_index_python.packages import get_package_prefix

        path = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
    except (ImportError, LookupError, OSError):  # no ament index (a plain venv)
        return None
    return path if path.is_file() else None


class GraphProcesses:
    """Each node of ``specs`` in its own process and its own session (a terminal's Ctrl-C
    reaches only the script, which stops them in order), its output in
    ``<log_dir>/<role>.log``. :meth:`stop` stops them in the reverse order of ``specs``
    (release the motors through the controller first: :meth:`GraphClient.emergency_stop`)."""

    def __init__(self, specs: list[NodeSpec], log_dir: Path, log_level: str = "warn"):
        self.log_dir = Path(log_dir)
        self.running: list[tuple[NodeSpec, subprocess.Popen, object]] = []
        try:
            for spec in specs:
                exe = find_executable(spec)
                if exe is None:
                    raise GraphError(f"cannot find the executable {spec.executable} "
                                     f"({spec.package})")
                log = open(self.log_dir / f"{spec.role}.log", "w")  # closed in stop()
                proc = subprocess.Popen([str(exe), *ros_arguments(spec, log_level)],
                                        stdout=log, stderr=subprocess.STDOUT,
                                        start_new_session=True)
                self.running.append((spec, proc, log))
        except BaseException:
            self.stop()
            raise

    def log_of(self, role: str) -> Path:
        return self.log_dir / f"{role}.log"

    def stop(self) -> None:
        """SIGINT to every process still running (last started first), wait, kill what is
        left after :data:`STOP_TIMEOUT_S`."""
        for _, proc, _ in reversed(self.running):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for _, proc, log in reversed(self.running):
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.close()
        self.running = []


class OneProcessGraph:
    """The graph's nodes composed in this process: each built by its class with the same
    ``--ros-args`` its process would get (:func:`tdcr_model.graph.ros_arguments`), all on one
    MultiThreadedExecutor spun in a background thread (each node keeps its callbacks in its
    own groups, so one node's long callback, e.g. a K(T_d) curve, does not stop the
    controller's loop). The driver, a lifecycle node, configures and activates itself (its
    ``autostart``)."""

    def __init__(self, specs: list[NodeSpec], log_level: str = "warn"):
        self.nodes: list[tuple[str, object]] = []
        self.error: BaseException | None = None
        try:
            for spec in specs:
                module, cls = spec.node_class.split(":")
                node_class = getattr(importlib.import_module(module), cls)
                self.nodes.append((spec.role,
                                   node_class(cli_args=ros_arguments(spec, log_level))))
        except BaseException:
            self._destroy()
            raise
        # all nodes share one GIL: with Python's default 5 ms switch interval the executor's
        # threads queue behind each other long enough for the controller to see the
        # simulator's 100 Hz measurements as stale (> 150 ms) several times a minute
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
        self.executor = MultiThreadedExecutor(num_threads=len(self.nodes) + 2)
        for _, node in self.nodes:
            self.executor.add_node(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="tdcr graph", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and rclpy.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception as exc:  # reported by stop(); a shut-down context is a stop too
            if rclpy.ok():
                self.error = exc

    def stop(self) -> None:
        """Stop spinning (no new callbacks, the running ones finish), close the bag, release
        the hardware, destroy the nodes."""
        self._stop.set()
        self._thread.join(timeout=STOP_TIMEOUT_S)
        self._drain(timeout_s=STOP_TIMEOUT_S)
        self.executor.shutdown(timeout_sec=STOP_TIMEOUT_S)
        self._destroy()
        if self.error is not None:
            print(f"the graph's executor stopped with {self.error!r}", file=sys.stderr)

    def _drain(self, timeout_s: float) -> None:
        """Wait for the callbacks still running on the executor's thread pool. rclpy 7.1's
        ``Executor.shutdown`` does not wait for them (its check of ``_is_shutdown`` comes after
        setting it), and a node destroyed under a running callback raises InvalidHandle in it;
        the handler list is private, hence the getattr."""
        deadline = time.monotonic() + timeout_s
        for handler in list(getattr(self.executor, "_futures", [])):
            while not handler.done() and time.monotonic() < deadline:
                time.sleep(0.01)
            if handler.done() and handler.exception() is not None and self.error is None:
                self.error = handler.exception()

    def _destroy(self) -> None:
        for _role, node in reversed(self.nodes):
            if hasattr(node, "close"):  # the recorder: a readable bag
                counts = node.close()
                print(f"bag {node.bag_path} closed: {sum(counts.values())} messages on "
                      f"{len(counts)} topics")
            if hasattr(node, "shutdown_hardware"):  # the driver: motors released, link closed
                node.shutdown_hardware()
            node.destroy_node()
        self.nodes = []


# ---------------------------------------------------------------------------- the script's node
def call_service(executor, client, request, timeout_s: float = 30.0):
    """Call a service from a script (never from a callback): wait for it, ``call_async`` and
    spin ``executor`` until the answer; None when it is not there or does not answer."""
    if not client.wait_for_service(timeout_sec=timeout_s):
        return None
    future = client.call_async(request)
    t0 = time.monotonic()
    while not future.done() and time.monotonic() - t0 < timeout_s:
        executor.spin_once(timeout_sec=0.05)
    return future.result() if future.done() else None


@dataclass
class Live:
    """What a script's node has seen of the graph (monotonic times, s)."""

    setpoint: tuple[float, float] | None = None
    #: (t, T1, T2) of the measured tensions
    measured: deque = field(default_factory=lambda: deque(
        maxlen=int(HISTORY_S * TENSION_RATE_HZ)))
    #: (t, x, y, theta) of the measured tip
    tips: deque = field(default_factory=lambda: deque(maxlen=int(HISTORY_S * TIP_RATE_HZ)))
    predicted_tip: float | None = None
    margin: float | None = None
    stable: bool | None = None
    state: SofteningState | None = None
    controller_mode: float | None = None  # tension_controller ~/state data[1]

    @property
    def tip(self) -> tuple[float, float] | None:
        """The last measured tip position (m)."""
        return self.tips[-1][1:3] if self.tips else None

    def window(self, samples, now: float, seconds: float) -> list:
        """The samples of the last ``seconds``."""
        return [s for s in samples if now - s[0] <= seconds]


class GraphClient:
    """A script's node on the graph in ``/tdcr``: subscriptions to the tensions, setpoints,
    measured and predicted tip, stability margin, softening and controller state (into
    :class:`Live`), clients of the controller's ``enable``/``emergency_stop`` and the
    softening node's ``set_command``, and waiting by spinning its own executor."""

    def __init__(self, name: str, namespace: str = "", history_s: float = HISTORY_S):
        self.node = rclpy.create_node(name, namespace=namespace)
        self.ex = rclpy.executors.SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.live = Live(measured=deque(maxlen=int(history_s * TENSION_RATE_HZ)),
                         tips=deque(maxlen=int(history_s * TIP_RATE_HZ)))
        reliable = QoSProfile(depth=50)
        n, ns = self.node, f"/{NAMESPACE}"
        n.create_subscription(JointState, f"{ns}/tendon_tensions", self._on_tensions,
                              qos_profile_sensor_data)
        n.create_subscription(JointState, f"{ns}/tension_setpoints", self._on_setpoints,
                              reliable)
        n.create_subscription(PoseStamped, f"{ns}/measured_tip", self._on_tip, reliable)
        n.create_subscription(PoseStamped, f"{ns}/predicted_tip", self._on_predicted_tip,
                              reliable)
        n.create_subscription(StabilityMargin, f"{ns}/stability_margin", self._on_margin,
                              reliable)
        n.create_subscription(SofteningState, f"{ns}/softening/state",
                              lambda m: setattr(self.live, "state", m), reliable)
        n.create_subscription(Float64MultiArray, f"{ns}/tension_controller/state",
                              lambda m: setattr(self.live, "controller_mode", m.data[1]),
                              reliable)
        self.enable = n.create_client(SetBool, f"{ns}/tension_controller/enable")
        self.estop = n.create_client(Trigger, f"{ns}/tension_controller/emergency_stop")
        self.command = n.create_client(SetSofteningCommand, f"{ns}/softening/set_command")

    # ------------------------------------------------------------------ subscriptions
    def _on_tensions(self, m: JointState) -> None:
        try:
            t1, t2 = tensions_from_joint_state(m)
        except ValueError:
            return
        self.live.measured.append((time.monotonic(), t1, t2))

    def _on_setpoints(self, m: JointState) -> None:
        try:
            self.live.setpoint = tensions_from_joint_state(m)
        except ValueError:
            return

    def _on_tip(self, m: PoseStamped) -> None:
        try:
            theta = angle_from_quaternion(m.pose.orientation)
        except ValueError:
            return
        self.live.tips.append((time.monotonic(), m.pose.position.x, m.pose.position.y, theta))

    def _on_predicted_tip(self, m: PoseStamped) -> None:
        try:
            self.live.predicted_tip = angle_from_quaternion(m.pose.orientation)
        except ValueError:
            return

    def _on_margin(self, m: StabilityMargin) -> None:
        self.live.margin, self.live.stable = m.margin, m.stable

    # ------------------------------------------------------------------ waiting
    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=min(SPIN_PERIOD_S, max(0.0, end - time.monotonic())))

    def call(self, client, request, timeout_s: float = 30.0):
        return call_service(self.ex, client, request, timeout_s)

    def tracking(self, target, window_s: float, tol_n: float) -> bool:
        """Both tendons' mean measured tension over the last ``window_s`` within ``tol_n``
        of ``target`` (:func:`~tdcr_softening.experiment.protocol.tracking_settled`)."""
        m = list(self.live.measured)
        if not m:
            return False
        return tracking_settled([s[0] for s in m], [s[1:] for s in m], target,
                                time.monotonic(), window_s, tol_n)

    def tip_drift(self, window_s: float) -> float:
        """How far the measured tip moved within the last ``window_s`` (m; nan with too few
        samples)."""
        p = list(self.live.tips)
        if not p:
            return math.nan
        return tip_drift_m([s[0] for s in p], [s[1:3] for s in p], time.monotonic(), window_s)

    def emergency_stop(self, timeout_s: float = 5.0) -> bool:
        """The controller's emergency stop (motors released); True when it answered."""
        res = self.call(self.estop, Trigger.Request(), timeout_s)
        return res is not None and res.success

    def controller_running(self, attempts: int = 3, timeout_s: float = 30.0) -> bool:
        """Wait for the controller's start-up (wiring check, pretension) to reach RUNNING;
        a start-up disturbed by the load of several processes starting together (a stale
        measurement, a transient on the other tendon) ends in FAULT: enable it again, up to
        ``attempts`` times."""
        live = self.live
        for attempt in range(attempts + 1):
            t0 = time.monotonic()
            # after a restart, states of the old FAULT may still be queued: a FAULT counts
            # only once the controller has been seen out of it
            restarted = attempt == 0
            while time.monotonic() - t0 < timeout_s:
                self.ex.spin_once(timeout_sec=0.05)
                if live.controller_mode == MODE_RUNNING:
                    return True
                if live.controller_mode == MODE_FAULT and restarted:
                    break
                if live.controller_mode not in (None, MODE_FAULT):
                    restarted = True
            if attempt < attempts:
                print(f"controller start-up failed, restarting it ({attempt + 1}/{attempts})",
                      flush=True)
                live.controller_mode = None
                time.sleep(1.0)
                self.call(self.enable, SetBool.Request(data=True), timeout_s=10.0)
        return False

    def controller_already_running(self, timeout_s: float = 5.0) -> bool:
        """Attached to a running graph: the controller's state says RUNNING within
        ``timeout_s`` (nothing is enabled)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.spin_for(0.05)
            if self.live.controller_mode == MODE_RUNNING:
                return True
        return False

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()


def mean_or_nan(values) -> float:
    """The mean of ``values`` (NaN when there are none)."""
    values = list(values)
    return math.fsum(values) / len(values) if values else math.nan
