"""The probe of the control-loop tests (uniquely named helper module): a node in the test
process that publishes setpoints and records tensions, commands, the controller's state and
/diagnostics; and the step-response measures of the issue (settling of the 0.5 s moving mean
into +-0.1 N, overshoot, steady-state standard deviation)."""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from support.processes import stop_all
from support.tolerances import SETTLE_BAND_N

TIMEOUT_S = 20.0
RUNNING = 2.0


def secs(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class Rig:
    """Probe node: setpoints out; tensions, commands, state, diagnostics in."""

    def __init__(self, context, name, ns):
        self.ns = ns
        self.node = n = rclpy.create_node(name, context=context)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(n)
        self.tensions, self.commands, self.states, self.diag = [], [], [], []
        n.create_subscription(JointState, f"{ns}/tendon_tensions",
                              self.tensions.append, qos_profile_sensor_data)
        n.create_subscription(Float64MultiArray, f"{ns}/motor_commands",
                              lambda m: self.commands.append((time.monotonic(), list(m.data))),
                              10)
        n.create_subscription(Float64MultiArray, f"{ns}/tension_controller/state",
                              self.states.append, 10)
        n.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, 10)
        self.pub_sp = n.create_publisher(JointState, f"{ns}/tension_setpoints",
                                         QoSProfile(depth=10))
        self.enable = n.create_client(SetBool, f"{ns}/tension_controller/enable")
        self.estop = n.create_client(Trigger, f"{ns}/tension_controller/emergency_stop")

    def spin(self, seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)
            if until is not None and until():
                return True
        return until() if until is not None else True

    def mode(self):
        return self.states[-1].data[1] if self.states else None

    def setpoint(self, t1, t2):
        self.pub_sp.publish(JointState(name=["tendon_1", "tendon_2"], effort=[t1, t2]))

    def held_setpoint(self):
        d = self.states[-1].data
        return d[3], d[9]

    def call(self, client, request):
        assert client.wait_for_service(timeout_sec=TIMEOUT_S)
        fut = client.call_async(request)
        self.spin(TIMEOUT_S, until=fut.done)
        return fut.result()

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def hold(rig, setpoint, timeout_s=TIMEOUT_S) -> bool:
    """Publish ``setpoint`` until the running controller holds it (a starved machine may have
    made the controller restart after a stale measurement: it then rejects until running)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if rig.mode() == RUNNING:
            rig.setpoint(*setpoint)
        if rig.spin(0.5, until=lambda: rig.mode() == RUNNING
                    and rig.held_setpoint() == tuple(setpoint)):
            return True
    return False


def step_response(probe, before, after, settle_wait_s=1.5, record_s=4.5):
    probe.setpoint(*before)
    probe.spin(settle_wait_s)
    probe.tensions.clear()
    probe.setpoint(*after)
    t_step = time.time()
    probe.spin(record_s)
    t = np.array([secs(m.header.stamp) for m in probe.tensions]) - t_step
    y = np.array([list(m.effort) for m in probe.tensions])
    return t, y


def assess(t, y, before, target):
    """(settling time of the 0.5 s moving mean into +-0.1 N, overshoot of the 0.1 s mean in
    % of the step, standard deviation of the raw samples after settling)."""
    dt = np.median(np.diff(t))
    w = max(1, round(0.5 / dt))
    mean = np.convolve(y, np.ones(w) / w, mode="valid")
    tm = t[w - 1:]
    outside = np.nonzero(np.abs(mean - target) > SETTLE_BAND_N)[0]
    if not outside.size:
        settle = tm[0]
    elif outside[-1] + 1 >= tm.size:  # still outside at the end: never settled
        settle = math.inf
    else:
        settle = tm[outside[-1] + 1]
    short = np.convolve(y, np.ones(max(1, round(0.1 / dt))) / max(1, round(0.1 / dt)),
                        mode="valid")
    step = abs(target - before)
    over = (max(0.0, (short - target).max() if target > before else (target - short).max())
            / step * 100 if step > 0 else 0.0)
    steady = y[t > max(settle, 0) + 0.0] if math.isfinite(settle) else y
    return settle, over, float(np.std(steady))


@contextlib.contextmanager
def running(ros_context, name: str, processes, timeout_s: float = TIMEOUT_S):
    """A :class:`Rig` probe ``name`` once the controller of ``processes`` (already started) is
    RUNNING; on exit the probe is closed and the processes stopped
    (:func:`support.processes.stop_all`)."""
    probe = Rig(ros_context, name, "/tdcr")
    try:
        assert probe.spin(timeout_s, until=lambda: probe.mode() == RUNNING), \
            f"controller not running (mode {probe.mode()})"
        yield probe
    finally:
        probe.close()
        stop_all(*processes)

