"""Latency and sustained rate of the driver node: ADC frame into the pty -> JointState received.

    python bench/driver_bench.py [--seconds 60] [--quick] [--rate 200] [--json]

In the same run:

* **bare DDS**: a publisher in its own process sends sensor_msgs/JointState (sensor-data QoS)
  stamped with its CLOCK_MONOTONIC send time; this process receives it: the middleware floor.
* **driver**: the fake Arduino (``tdcr_driver.fakes.arduino``) in this process writes ADC frames
  into a pty; the real driver node (``driver_node``, its own process) reads them and publishes
  ``tendon_tensions``; this process receives them. Each frame carries a unique id in its two
  ADC counts (the driver is run with offset 0 and gain 0.001 N/count, so the efforts give the
  counts back) and the fake's ``os.write`` time of each frame is recorded, so every message is
  matched to the frame it came from. The stream runs at ``--rate`` (default 200 Hz) for
  ``--seconds`` (default 60, ``--quick`` 10); frames written vs messages received give the drops.
  The fake's device thread integrates the rig plant meanwhile (``tdcr_driver.plant.RigPlant``,
  1 ms substeps): simulated vs wall time shows whether it keeps real time.

Target (issue 5): driver median <= bare median + 2 ms; no drops at 200 Hz.
"""

from __future__ import annotations

import argparse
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
CONFIG = ROOT / "src" / "tdcr_driver" / "config" / "driver.yaml"
TARGET_OVER_BARE_MS = 2.0
GAIN_N_PER_COUNT = 0.001
ID_MODULUS = 1024 * 1024

BARE_PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    rate, count = float(sys.argv[1]), int(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("bare_publisher")
    pub = node.create_publisher(JointState, "/bench/bare", qos_profile_sensor_data)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.5)   # let discovery settle both ways
    period = 1.0 / rate
    t_next = time.monotonic()
    for i in range(count):
        t_next += period
        delay = t_next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        msg = JointState()
        msg.name = ["tendon_1", "tendon_2"]
        msg.effort = [float(i), 0.0]
        sec, nsec = divmod(time.monotonic_ns(), 1_000_000_000)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        pub.publish(msg)
    time.sleep(0.3)
    node.destroy_node()
    rclpy.shutdown()
""")


def _stats(latencies_s: list[float]) -> dict:
    if not latencies_s:
        return {"n": 0, "median_ms": float("nan"), "p99_ms": float("nan"),
                "max_ms": float("nan")}
    ms = sorted(x * 1e3 for x in latencies_s)
    p99 = ms[min(len(ms) - 1, round(0.99 * (len(ms) - 1)))]
    return {"n": len(ms), "median_ms": statistics.median(ms), "p99_ms": p99, "max_ms": ms[-1]}


def _make_id_fake():
    """A FakeArduino whose ADC counts are a running frame id, with each frame's write time.

    Its device thread still integrates the rig plant and each frame still reads the plant's
    measurement, so the bench also shows whether the fake keeps real time."""
    from tdcr_driver.fakes.arduino import FakeArduino

    class IdFake(FakeArduino):
        """Records time.monotonic() right after the os.write() that carried each ADC frame
        (FakeArduino counts ``frames_sent`` just after writing; no frames are delayed here)."""

        def __init__(self, *args, **kwargs):
            self.next_id = 0
            self.pending: list[int] = []
            self.write_time: dict[int, float] = {}
            self._frames_sent = 0
            super().__init__(*args, **kwargs)

        def adc_counts(self):      # called once per ADC frame, under the fake's lock
            super().adc_counts()   # the plant's measurement, as for a real frame
            i = self.next_id % ID_MODULUS
            self.next_id += 1
            self.pending.append(i)
            return divmod(i, 1024)

        @property
        def frames_sent(self):
            return self._frames_sent

        @frames_sent.setter
        def frames_sent(self, value):
            t = time.monotonic()
            self._frames_sent = value
            if value:
                for i in self.pending:
                    self.write_time[i] = t
                self.pending.clear()

    return IdFake(reset_delay_s=0.3)


def run(seconds: float, rate_hz: float, bare_seconds: float) -> dict:
    from tdcr_model.graph import isolate

    isolate(prefix="tdcr-bench-")
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("driver_bench")
    lock = threading.Lock()
    bare: list[float] = []
    driver_rx: dict[int, float] = {}
    duplicates = [0]

    def on_bare(msg):
        t = time.monotonic_ns()
        sent = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with lock:
            bare.append((t - sent) * 1e-9)

    def on_driver(msg):
        t = time.monotonic()
        c1 = round(msg.effort[0] / GAIN_N_PER_COUNT)
        c2 = round(msg.effort[1] / GAIN_N_PER_COUNT)
        i = c1 * 1024 + c2
        with lock:
            if i in driver_rx:
                duplicates[0] += 1
            else:
                driver_rx[i] = t

    node.create_subscription(JointState, "/bench/bare", on_bare, qos_profile_sensor_data)
    node.create_subscription(JointState, "/tdcr/tendon_tensions", on_driver,
                             qos_profile_sensor_data)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()

    result: dict = {"rate_hz": rate_hz, "seconds": seconds}
    try:
        # ---- bare DDS floor
        count = int(bare_seconds * rate_hz)
        pub = subprocess.run([sys.executable, "-c", BARE_PUBLISHER, str(rate_hz), str(count)],
                             capture_output=True, text=True, timeout=bare_seconds + 60)
        if pub.returncode != 0:
            raise RuntimeError(f"bare publisher failed: {pub.stderr[-2000:]}")
        time.sleep(0.2)
        with lock:
            result["bare"] = _stats(bare)
            result["bare"]["sent"] = count

        # ---- driver: fake device -> pty -> driver node -> DDS -> here
        fake = _make_id_fake()
        fake.start()
        args = [str(BIN / "driver_node"), "--ros-args", "--params-file", str(CONFIG),
                "-p", f"port:={fake.port}", "-p", f"sensor_rate_hz:={rate_hz}",
                "-p", "adc.offset_counts:=[0.0, 0.0]",
                "-p", f"adc.gain_n_per_count:=[{GAIN_N_PER_COUNT}, {GAIN_N_PER_COUNT}]"]
        driver = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline:
                with lock:
                    if len(driver_rx) >= 20:
                        break
                time.sleep(0.05)
            else:
                raise RuntimeError("no tendon_tensions from the driver within 30 s")
            time.sleep(1.0)    # warm up: discovery, the device's first STATUS, caches
            t0, plant_t0 = time.monotonic(), fake.plant.time_s
            time.sleep(seconds)
            t1, plant_t1 = time.monotonic(), fake.plant.time_s
            time.sleep(0.5)    # let the last frames arrive
            with lock:
                writes = {i: t for i, t in fake.write_time.items() if t0 <= t <= t1}
                received = {i: driver_rx[i] for i in writes if i in driver_rx}
                dups = duplicates[0]
        finally:
            driver.terminate()
            try:
                driver.wait(timeout=10)
            except subprocess.TimeoutExpired:
                driver.kill()
                driver.wait()
            fake.stop()
        lat = [received[i] - writes[i] for i in received]
        result["driver"] = _stats(lat)
        result["driver"].update({
            "frames_written": len(writes), "messages_received": len(received),
            "dropped": len(writes) - len(received), "duplicates": dups,
            "frame_rate_hz": len(writes) / (t1 - t0)})
        result["plant"] = {"simulated_s": plant_t1 - plant_t0, "wall_s": t1 - t0,
                           "realtime_ratio": (plant_t1 - plant_t0) / (t1 - t0),
                           "max_lag_ms": fake.plant.max_lag_s * 1e3}
    finally:
        stop.set()
        spinner.join(timeout=5)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()

    b, d = result["bare"], result["driver"]
    result["over_bare_median_ms"] = d["median_ms"] - b["median_ms"]
    result["target_over_bare_ms"] = TARGET_OVER_BARE_MS
    result["latency_target_met"] = result["over_bare_median_ms"] <= TARGET_OVER_BARE_MS
    result["no_drops"] = d["dropped"] == 0
    return result


def _table(r: dict) -> str:
    b, d, pl = r["bare"], r["driver"], r["plant"]
    lines = [
        f"driver bench: {r['rate_hz']:.0f} Hz ADC stream for {r['seconds']:.0f} s "
        f"(driver in its own process, subscriber here)",
        f"{'':34s}{'n':>7s}{'median ms':>11s}{'p99 ms':>9s}{'max ms':>9s}",
        f"{'bare DDS publish -> receive':34s}{b['n']:7d}{b['median_ms']:11.3f}"
        f"{b['p99_ms']:9.3f}{b['max_ms']:9.3f}",
        f"{'pty write -> JointState received':34s}{d['n']:7d}{d['median_ms']:11.3f}"
        f"{d['p99_ms']:9.3f}{d['max_ms']:9.3f}",
        f"{'ratio driver / bare':34s}{'':7s}{d['median_ms'] / b['median_ms']:11.2f}"
        f"{d['p99_ms'] / b['p99_ms']:9.2f}",
        f"median over bare: {r['over_bare_median_ms']:.3f} ms (target <= "
        f"{r['target_over_bare_ms']:.1f} ms): {'met' if r['latency_target_met'] else 'MISSED'}",
        f"frames written {d['frames_written']} ({d['frame_rate_hz']:.1f} Hz), messages "
        f"received {d['messages_received']}, dropped {d['dropped']}, duplicates "
        f"{d['duplicates']}: {'no drops' if r['no_drops'] else 'DROPS'}",
        f"fake's rig plant: {pl['simulated_s']:.3f} s simulated in {pl['wall_s']:.3f} s "
        f"(ratio {pl['realtime_ratio']:.4f}), largest lag {pl['max_lag_ms']:.1f} ms",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="sustained stream (s)")
    ap.add_argument("--quick", action="store_true", help="10 s stream, 5 s bare floor")
    ap.add_argument("--rate", type=float, default=200.0, help="ADC rate (Hz)")
    ap.add_argument("--bare-seconds", type=float, default=10.0, help="bare DDS floor (s)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    a = ap.parse_args(argv)
    seconds, bare_s = (10.0, 5.0) if a.quick else (a.seconds, a.bare_seconds)
    r = run(seconds, a.rate, bare_s)
    print(json.dumps(r, indent=2) if a.json else _table(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
