"""Control-loop period and command latency of the tension controller, beside bare loops.

    python bench/control_bench.py [--seconds 60] [--latency-seconds 20] [--quick] [--json]

Everything runs in its own process and is observed by this one over DDS (the same receive
path for every row), concurrently, so all rows share the machine's load:

* **Loop period** at 20 Hz and at 200 Hz (one phase each, ``--seconds`` long, default 60):
  - *bare sleep loop*: ``time.sleep`` to absolute deadlines, publishing a Float64MultiArray
    per period;
  - *bare rclpy timer*: ``create_timer`` at the rate, publishing per tick;
  - *controller (measurement trigger)* and *controller (timer trigger)*: the real
    ``tension_controller`` (``loop_trigger`` measurement / timer), each fed by a sensor process
    that publishes ``tendon_tensions`` at max(100 Hz, rate) from a first-order tendon plant
    driven by the controller's commands (54 N stall, 0.1 s), so the wiring check passes and the
    controller is RUNNING; its ``motor_commands`` are the ticks.
  Per row: the intervals between received messages; median, p99 and max of |interval - T|
  (ms) and the missed periods (intervals > 1.5 T), each with the ratio to the bare rclpy
  timer.
* **Command latency** (``--latency-seconds``, default 20): sensors publish readings at the
  control rate (20 Hz) stamped with their CLOCK_MONOTONIC send time; the time from a reading's
  send to the receipt here of the first command after it: through the controller (measurement
  and timer trigger, both RUNNING), and through a bare *echo* process that republishes each
  reading as a command at once (the DDS floor: two hops). controller - echo = what the
  controller adds between a new measurement and the command leaving it.

Targets (issue 6): period p99 error within 1.5x of the bare rclpy timer's; at 20 Hz no more
missed periods than the bare timer; latency median <= 1 ms above the bare (echo) median.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CONFIG = ROOT / "src" / "tdcr_driver" / "config" / "tension_controller.yaml"
P99_RATIO_TARGET = 1.5
LATENCY_OVER_BARE_MS = 1.0

_PRELUDE = """
import sys, time, math
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from std_msgs.msg import Float64MultiArray
from sensor_msgs.msg import JointState
ns, rate, seconds = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node("bench_" + ns.strip("/"))
def spin_for_seconds():
    ex = SingleThreadedExecutor(); ex.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    node.destroy_node(); rclpy.shutdown()
"""

#: a loop that sleeps to absolute deadlines and publishes each period
BARE_SLEEP = textwrap.dedent(_PRELUDE + """
pub = node.create_publisher(Float64MultiArray, ns + "/motor_commands", QoSProfile(depth=10))
period, t_next, end = 1.0 / rate, time.monotonic(), time.monotonic() + seconds
while time.monotonic() < end:
    t_next += period
    delay = t_next - time.monotonic()
    if delay > 0:
        time.sleep(delay)
    pub.publish(Float64MultiArray(data=[0.0, 0.0]))
node.destroy_node(); rclpy.shutdown()
""")

#: an rclpy timer publishing each tick
BARE_TIMER = textwrap.dedent(_PRELUDE + """
pub = node.create_publisher(Float64MultiArray, ns + "/motor_commands", QoSProfile(depth=10))
node.create_timer(1.0 / rate, lambda: pub.publish(Float64MultiArray(data=[0.0, 0.0])))
spin_for_seconds()
""")

#: tendon_tensions from a first-order plant driven by motor_commands, stamped with the send time
SENSOR = textwrap.dedent(_PRELUDE + """
STALL_N, TAU_S = 54.0, 0.1
duty, tension = [0.0, 0.0], [0.0, 0.0]
def on_cmd(msg):
    if len(msg.data) >= 2:
        duty[:] = [float(msg.data[0]), float(msg.data[1])]
node.create_subscription(Float64MultiArray, ns + "/motor_commands", on_cmd, QoSProfile(depth=10))
pub = node.create_publisher(JointState, ns + "/tendon_tensions", qos_profile_sensor_data)
last = [time.monotonic()]
def tick():
    now = time.monotonic()
    a = 1.0 - math.exp(-(now - last[0]) / TAU_S)
    last[0] = now
    for j in range(2):
        tension[j] = max(0.0, tension[j] + a * (STALL_N * duty[j] - tension[j]))
    msg = JointState(name=["tendon_1", "tendon_2"], effort=list(tension))
    sec, nsec = divmod(time.monotonic_ns(), 1_000_000_000)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    pub.publish(msg)
node.create_timer(1.0 / rate, tick)
spin_for_seconds()
""")

#: republishes each reading as a command at once (the DDS floor of the latency)
ECHO = textwrap.dedent(_PRELUDE + """
pub = node.create_publisher(Float64MultiArray, ns + "/motor_commands", QoSProfile(depth=10))
node.create_subscription(JointState, ns + "/tendon_tensions",
                         lambda m: pub.publish(Float64MultiArray(data=[0.0, 0.0])),
                         qos_profile_sensor_data)
spin_for_seconds()
""")


def _percentile(sorted_values: list[float], q: float) -> float:
    return sorted_values[min(len(sorted_values) - 1, round(q * (len(sorted_values) - 1)))]


def period_stats(times_s: list[float], period_s: float) -> dict:
    """|interval - T| statistics (ms) and missed periods (intervals > 1.5 T)."""
    if len(times_s) < 3:
        nan = float("nan")
        return {"n": len(times_s), "median_ms": nan, "p99_ms": nan, "max_ms": nan,
                "missed": 0, "rate_hz": nan}
    intervals = [b - a for a, b in itertools.pairwise(times_s)]
    err = sorted(abs(i - period_s) * 1e3 for i in intervals)
    return {"n": len(intervals), "median_ms": statistics.median(err),
            "p99_ms": _percentile(err, 0.99), "max_ms": err[-1],
            "missed": sum(1 for i in intervals if i > 1.5 * period_s),
            "rate_hz": len(intervals) / (times_s[-1] - times_s[0])}


def latency_stats(latencies_s: list[float]) -> dict:
    if not latencies_s:
        nan = float("nan")
        return {"n": 0, "median_ms": nan, "p99_ms": nan, "max_ms": nan}
    ms = sorted(x * 1e3 for x in latencies_s)
    return {"n": len(ms), "median_ms": statistics.median(ms), "p99_ms": _percentile(ms, 0.99),
            "max_ms": ms[-1]}


class Observer:
    """This process's node: receive times of motor_commands per namespace, readings' send
    stamps, and the controllers' mode (from ~/state)."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node("control_bench")
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.lock = threading.Lock()
        self.commands: dict[str, list[float]] = {}
        self.readings: dict[str, list[float]] = {}
        self.modes: dict[str, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            self.ex.spin_once(timeout_sec=0.05)

    def watch(self, ns: str, readings: bool = False, controller: bool = False) -> None:
        from rclpy.qos import QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        self.commands[ns] = []

        def on_cmd(_msg, ns=ns):
            t = time.monotonic()
            with self.lock:
                self.commands[ns].append(t)
        self.node.create_subscription(Float64MultiArray, f"{ns}/motor_commands", on_cmd,
                                      QoSProfile(depth=100))
        if readings:
            self.readings[ns] = []

            def on_reading(msg, ns=ns):
                sent = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                with self.lock:
                    self.readings[ns].append(sent)
            self.node.create_subscription(JointState, f"{ns}/tendon_tensions", on_reading,
                                          qos_profile_sensor_data)
        if controller:
            def on_state(msg, ns=ns):
                with self.lock:
                    self.modes[ns] = msg.data[1]
            self.node.create_subscription(Float64MultiArray, f"{ns}/tension_controller/state",
                                          on_state, QoSProfile(depth=10))

    def window(self, ns: str, t0: float, t1: float) -> list[float]:
        with self.lock:
            return [t for t in self.commands[ns] if t0 <= t <= t1]

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown()


def _script(code: str, ns: str, rate: float, seconds: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code, ns, str(rate), str(seconds)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _controller(ns: str, rate: float, trigger: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "tension_controller"), "--ros-args", "--params-file", str(CONFIG),
         "-r", f"__ns:={ns}", "-p", f"control_rate_hz:={rate}", "-p", f"loop_trigger:={trigger}",
         "-p", "stale_timeout_min_s:=0.5"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _wait_running(obs: Observer, names: list[str], timeout_s: float = 60.0) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        with obs.lock:
            if all(obs.modes.get(n) == 2.0 for n in names):
                return
        time.sleep(0.1)
    with obs.lock:
        modes = {n: obs.modes.get(n) for n in names}
    raise RuntimeError(f"controllers not running within {timeout_s:.0f} s: modes {modes}")


def run_periods(obs: Observer, rate: float, seconds: float, tag: str) -> dict:
    """One phase: bare sleep, bare timer and both controllers, concurrently, for ``seconds``."""
    warm, sensor_rate = 3.0, max(100.0, rate)
    rows = {"bare sleep loop": f"/{tag}_sleep", "bare rclpy timer": f"/{tag}_timer",
            "controller, measurement trigger": f"/{tag}_ctrl_meas",
            "controller, timer trigger": f"/{tag}_ctrl_timer"}
    for key, ns in rows.items():
        obs.watch(ns, controller=key.startswith("controller"))
    procs = []
    try:
        for key in ("controller, measurement trigger", "controller, timer trigger"):
            ns = rows[key]
            trigger = "measurement" if "measurement" in key else "timer"
            procs.append(_controller(ns, rate, trigger))
            procs.append(_script(SENSOR, ns, sensor_rate, seconds + 120.0))
        _wait_running(obs, [rows["controller, measurement trigger"],
                            rows["controller, timer trigger"]])
        procs.append(_script(BARE_SLEEP, rows["bare sleep loop"], rate, seconds + 2 * warm))
        procs.append(_script(BARE_TIMER, rows["bare rclpy timer"], rate, seconds + 2 * warm))
        time.sleep(warm)
        t0 = time.monotonic()
        time.sleep(seconds)
        t1 = time.monotonic()
    finally:
        _stop(procs)
    out = {key: period_stats(obs.window(ns, t0, t1), 1.0 / rate) for key, ns in rows.items()}
    with obs.lock:
        out["modes"] = {k: obs.modes.get(rows[k]) for k in rows if k.startswith("controller")}
    return out


def run_latency(obs: Observer, seconds: float, rate: float = 20.0) -> dict:
    """Readings at the control rate; first command after each reading, per path."""
    rows = {"bare DDS echo": "/lat_echo", "controller, measurement trigger": "/lat_ctrl_meas",
            "controller, timer trigger": "/lat_ctrl_timer"}
    for key, ns in rows.items():
        obs.watch(ns, readings=True, controller=key.startswith("controller"))
    procs = []
    try:
        for key in ("controller, measurement trigger", "controller, timer trigger"):
            ns = rows[key]
            procs.append(_controller(ns, rate, "measurement" if "measurement" in key
                                     else "timer"))
            procs.append(_script(SENSOR, ns, rate, seconds + 120.0))
        _wait_running(obs, [rows["controller, measurement trigger"],
                            rows["controller, timer trigger"]])
        procs.append(_script(ECHO, rows["bare DDS echo"], rate, seconds + 10.0))
        procs.append(_script(SENSOR, rows["bare DDS echo"], rate, seconds + 10.0))
        time.sleep(3.0)
        t0 = time.monotonic()
        time.sleep(seconds)
        t1 = time.monotonic()
    finally:
        _stop(procs)
    out = {}
    for key, ns in rows.items():
        with obs.lock:
            sent = sorted(t for t in obs.readings[ns] if t0 <= t <= t1)
            cmds = sorted(obs.commands[ns])
        lat, k = [], 0
        for s in sent:
            while k < len(cmds) and cmds[k] <= s:
                k += 1
            if k < len(cmds) and cmds[k] - s < 1.0 / rate:
                lat.append(cmds[k] - s)
        out[key] = latency_stats(lat)
    return out


def run(seconds: float, latency_seconds: float) -> dict:
    from tdcr_model.graph import isolate

    isolate(prefix="tdcr-bench-")
    obs = Observer()
    try:
        result = {"seconds": seconds, "latency_seconds": latency_seconds,
                  "period": {str(int(r)): run_periods(obs, r, seconds, f"p{int(r)}")
                             for r in (20.0, 200.0)},
                  "latency": run_latency(obs, latency_seconds)}
    finally:
        obs.close()
    checks = {}
    for rate, rows in result["period"].items():
        bare, ctrl = rows["bare rclpy timer"], rows["controller, measurement trigger"]
        checks[f"{rate} Hz p99 within {P99_RATIO_TARGET}x bare timer"] = \
            ctrl["p99_ms"] <= P99_RATIO_TARGET * bare["p99_ms"]
        if rate == "20":
            checks["20 Hz missed periods <= bare timer's"] = ctrl["missed"] <= bare["missed"]
    lat = result["latency"]
    over = lat["controller, measurement trigger"]["median_ms"] - lat["bare DDS echo"]["median_ms"]
    result["latency_over_bare_ms"] = over
    checks[f"latency median <= bare + {LATENCY_OVER_BARE_MS:g} ms"] = over <= LATENCY_OVER_BARE_MS
    result["checks"] = checks
    return result


def _ratio(a: float, b: float) -> str:
    return f"{a / b:7.2f}" if b > 0 else f"{'-':>7s}"


def table(r: dict) -> str:
    lines = [f"control bench: loop period over {r['seconds']:.0f} s per rate, latency over "
             f"{r['latency_seconds']:.0f} s (all rows concurrent, each in its own process)"]
    for rate, rows in r["period"].items():
        bare = rows["bare rclpy timer"]
        lines += ["", f"period error at {rate} Hz (|interval - T|, received here)",
                  f"{'':34s}{'n':>7s}{'rate Hz':>9s}{'median ms':>11s}{'p99 ms':>9s}"
                  f"{'max ms':>9s}{'missed':>8s}{'p99/timer':>10s}"]
        for key in ("bare sleep loop", "bare rclpy timer", "controller, measurement trigger",
                    "controller, timer trigger"):
            s = rows[key]
            lines.append(f"{key:34s}{s['n']:7d}{s['rate_hz']:9.2f}{s['median_ms']:11.3f}"
                         f"{s['p99_ms']:9.3f}{s['max_ms']:9.3f}{s['missed']:8d}"
                         f"{_ratio(s['p99_ms'], bare['p99_ms']):>10s}")
    lat = r["latency"]
    echo = lat["bare DDS echo"]
    lines += ["", "latency: reading sent -> first command received here (20 Hz readings)",
              f"{'':34s}{'n':>7s}{'median ms':>11s}{'p99 ms':>9s}{'max ms':>9s}"
              f"{'med/echo':>10s}"]
    for key in ("bare DDS echo", "controller, measurement trigger", "controller, timer trigger"):
        s = lat[key]
        lines.append(f"{key:34s}{s['n']:7d}{s['median_ms']:11.3f}{s['p99_ms']:9.3f}"
                     f"{s['max_ms']:9.3f}{_ratio(s['median_ms'], echo['median_ms']):>10s}")
    lines.append(f"controller (measurement trigger) over bare: {r['latency_over_bare_ms']:.3f} ms")
    lines += [""] + [f"{'met' if ok else 'MISSED':7s} {name}" for name, ok in r["checks"].items()]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="period phase per rate (s)")
    ap.add_argument("--latency-seconds", type=float, default=20.0, help="latency phase (s)")
    ap.add_argument("--quick", action="store_true", help="10 s per phase")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    a = ap.parse_args(argv)
    seconds, lat_s = (10.0, 10.0) if a.quick else (a.seconds, a.latency_seconds)
    r = run(seconds, lat_s)
    print(json.dumps(r, indent=2) if a.json else table(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
