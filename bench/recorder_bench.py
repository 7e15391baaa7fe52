"""Recorder soak: the simulated rig recorded for a long run (default 10 minutes).

    python bench/recorder_bench.py [--seconds 600] [--json]

Starts the simulator and the tension controller (20 Hz control, 100 Hz tensions) and the
recorder in their own processes, subscribes independently with the same QoS, changes the
setpoints every 10 s, SIGTERMs the recorder at the end and compares per topic: messages in the
bag, messages the independent subscriber got inside the bag's window, and the difference
(reliable topics must match exactly). Prints a table (or one JSON object) with the rates.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "tdcr_softening"))


#: Time for discovery and the controller's start-up before the recorded run (s).
SETTLE_S = 5.0
#: Setpoints are republished at this period and change every SETPOINT_CHANGE_S (s).
SETPOINT_PERIOD_S, SETPOINT_CHANGE_S = 0.5, 10.0


def record_rig(seconds: float, bag: Path, context=None, settle_s: float = SETTLE_S) -> dict:
    """The scenario (also run by tests/graph/test_rig_recording.py, shorter): the simulator
    and the tension controller in their own processes, ``tdcr_record -o bag``, and an
    independent subscriber in this process (``context``: an initialised rclpy context, or
    None to init and shut down the default one); the setpoints alternate between (3, 2) and
    (6, 2) N; after ``settle_s + seconds`` the recorder gets SIGTERM while the rig keeps
    running. Returns the recorder's exit code, the bag read back, and what the subscriber
    got: tension header stamps (sec, nanosec) and commands (receive time ns, data)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from tdcr_softening.bag import read_bag

    bindir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bindir / n), "--ros-args", "--log-level", "warn"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
             for n in ("simulator_node", "tension_controller")]
    own_context = context is None
    if own_context:
        rclpy.init()
    node = rclpy.create_node("recorder_bench", context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    got = {"/tdcr/tendon_tensions": [], "/tdcr/motor_commands": []}
    node.create_subscription(JointState, "/tdcr/tendon_tensions", lambda m: got[
        "/tdcr/tendon_tensions"].append((m.header.stamp.sec, m.header.stamp.nanosec)),
        qos_profile_sensor_data)
    node.create_subscription(Float64MultiArray, "/tdcr/motor_commands", lambda m: got[
        "/tdcr/motor_commands"].append((time.time_ns(), tuple(m.data))),
        QoSProfile(depth=1000))
    pub = node.create_publisher(JointState, "/tdcr/tension_setpoints", QoSProfile(depth=10))
    rec = subprocess.Popen([str(bindir / "tdcr_record"), "-o", str(bag)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    t0 = time.monotonic()
    next_pub = t0
    try:
        while time.monotonic() - t0 < seconds + settle_s:
            ex.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if now >= next_pub:
                next_pub += SETPOINT_PERIOD_S
                k = int((now - t0) // SETPOINT_CHANGE_S)
                pub.publish(JointState(name=["tendon_1", "tendon_2"],
                                       effort=[3.0 + 3.0 * (k % 2), 2.0]))
        rec.send_signal(signal.SIGTERM)  # mid-run: the rig keeps going
        rc = rec.wait(timeout=30)
        for _ in range(50):  # the subscriber gets what is still on its way
            ex.spin_once(timeout_sec=0.01)
    finally:
        if rec.poll() is None:
            rec.kill()
        for p in procs:
            p.terminate()
            p.wait(timeout=10)
        ex.shutdown()
        node.destroy_node()
        if own_context:
            rclpy.shutdown()
    return {"recorder_exit": rc, "bag": read_bag(bag), "tensions": got["/tdcr/tendon_tensions"],
            "commands": got["/tdcr/motor_commands"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from tdcr_model.graph import isolate
    from tdcr_softening.bag import compare_runs, compare_stamped

    isolate(prefix="tdcr-bench-")
    bag = Path(tempfile.mkdtemp(prefix="tdcr-soak-")) / "bag"
    run = record_rig(args.seconds, bag)
    rc, data = run["recorder_exit"], run["bag"]
    got = {"/tdcr/tendon_tensions": run["tensions"], "/tdcr/motor_commands": run["commands"]}
    # Compared where both listened (recording.compare_stamped / compare_runs): tensions by
    # header stamp over the common span, reliable commands by receive time (system clock,
    # this host) over the common span less 0.5 s at each end, where the bag's run must be
    # exactly a run of the subscriber's.
    rows = {}
    for topic in got:
        msgs = data.messages.get(topic, [])
        times = [t for t, _ in msgs]
        span = (times[-1] - times[0]) * 1e-9 if len(times) > 1 else 0.0
        sub = got[topic]
        if topic.endswith("tendon_tensions"):
            cmp = compare_stamped([(m.header.stamp.sec, m.header.stamp.nanosec)
                                   for _, m in msgs], sub)
            in_bag, window = cmp.in_bag, cmp.in_subscriber
            diff = len(cmp.missing_in_bag) + len(cmp.missing_in_subscriber)
        else:
            runs = compare_runs([(t, tuple(m.data)) for t, m in msgs], sub)
            in_bag, window = runs.bag_run, runs.subscriber_window
            diff = 0 if runs.contiguous else max(1, abs(len(window) - len(in_bag)))
        rows[topic] = {"bag": len(msgs), "subscriber_in_window": len(window),
                       "compared": len(in_bag), "difference": diff,
                       "rate_hz": len(msgs) / span if span else 0.0}
    ok = rc == 0 and rows["/tdcr/motor_commands"]["difference"] == 0
    report = {"seconds": args.seconds, "recorder_exit": rc, "rows": rows, "pass": ok,
              "bag": str(bag)}
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"recorder soak: {args.seconds:g} s of the simulated rig (recorder exit {rc})")
    print(f"{'topic':28} {'bag':>8} {'compared':>9} {'subscriber':>11} {'diff':>6} "
          f"{'rate Hz':>8}")
    for topic, r in rows.items():
        print(f"{topic:28} {r['bag']:8d} {r['compared']:9d} {r['subscriber_in_window']:11d} "
              f"{r['difference']:6d} {r['rate_hz']:8.2f}")
    print(f"reliable topics identical: {'pass' if ok else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
