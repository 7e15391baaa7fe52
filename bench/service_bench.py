"""Round trip of the model node's forward-statics service from another process.

    python bench/service_bench.py [--calls 400] [--json]

Prints, measured in the same run: the warm forward_statics service round trip (client in this
process, model node in its own process), a std_srvs/Trigger round trip to a trivial server in
its own process (the middleware floor), and the bare core solve (warm-started, in process).
Targets (issue 4, this 2-core machine kind): median <= 1.5 ms, p99 <= 5 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "tdcr_model"))

TARGET_MEDIAN_MS = 1.5
TARGET_P99_MS = 5.0

TRIGGER_SERVER = textwrap.dedent("""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_srvs.srv import Trigger
    rclpy.init()
    node = rclpy.create_node("trigger_floor")
    def answer(req, res):
        res.success = True
        return res
    node.create_service(Trigger, "/bench/trigger", answer)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
""")


def _pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))]


def _stats(ms):
    return {"median_ms": statistics.median(ms), "p99_ms": _pct(ms, 0.99), "max_ms": max(ms),
            "n": len(ms)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=400, help="calls per measurement")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    from tdcr_model.graph import isolate

    env = dict(isolate(prefix="tdcr-bench-"))
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from tdcr_model.design import preset
    from tdcr_model.statics import forward_statics
    from tdcr_msgs_py.srv import ForwardStatics

    bindir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bindir / "model_node")], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL),
             subprocess.Popen([sys.executable, "-c", TRIGGER_SERVER], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    rclpy.init()
    node = rclpy.create_node("service_bench")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    fwd = node.create_client(ForwardStatics, "/tdcr/model/forward_statics")
    trig = node.create_client(Trigger, "/bench/trigger")
    try:
        for c in (fwd, trig):
            if not c.wait_for_service(timeout_sec=30.0):
                print("service not available", file=sys.stderr)
                return 1

        def roundtrip(client, req):
            # spin_once until done: spin_until_future_complete adds ~2 ms of its own here
            t = time.perf_counter()
            fut = client.call_async(req)
            deadline = t + 5.0
            while not fut.done() and time.perf_counter() < deadline:
                ex.spin_once(timeout_sec=0.1)
            dt = (time.perf_counter() - t) * 1e3
            if not fut.done():
                raise RuntimeError("no answer")
            return dt, fut.result()

        # warm-up both paths (discovery, JIT in the node)
        for k in range(30):
            roundtrip(fwd, ForwardStatics.Request(tension_1=5.0 + 0.01 * k, tension_2=1.0))
            roundtrip(trig, Trigger.Request())
        fwd_ms, trig_ms, failures = [], [], 0
        for k in range(args.calls):
            t1 = 5.0 + 5.0 * (k % 100) / 100.0  # a slow sweep: each call is warm-started
            dt, res = roundtrip(fwd, ForwardStatics.Request(tension_1=t1, tension_2=1.0))
            failures += 0 if res.success else 1
            fwd_ms.append(dt)
            dt, _ = roundtrip(trig, Trigger.Request())
            trig_ms.append(dt)
        design = preset("paper-2disk")
        prev, core_ms = forward_statics(design, 5.0, 1.0), []
        for k in range(args.calls):
            r = forward_statics(design, 5.0 + 5.0 * (k % 100) / 100.0, 1.0, x0=prev)
            core_ms.append(r.wall_time_s * 1e3)
            prev = r
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        for p in procs:
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()

    rows = {"forward_statics service": _stats(fwd_ms), "std_srvs/Trigger (floor)":
            _stats(trig_ms), "core solve (in process)": _stats(core_ms)}
    f = rows["forward_statics service"]
    report = {"rows": rows, "failures": failures, "targets": {"median_ms": TARGET_MEDIAN_MS,
                                                                "p99_ms": TARGET_P99_MS},
              "pass": f["median_ms"] <= TARGET_MEDIAN_MS and f["p99_ms"] <= TARGET_P99_MS
              and failures == 0,
              "median_over_floor_ms": f["median_ms"] - rows["std_srvs/Trigger (floor)"][
                  "median_ms"],
              "load_average": list(os.getloadavg())}
    if args.json:
        print(json.dumps(report))
        return 0
    floor = rows["std_srvs/Trigger (floor)"]["median_ms"]
    print(f"model service round trip ({args.calls} calls each; load average "
          f"{report['load_average'][0]:.2f})")
    print(f"{'measurement':<28} {'median ms':>10} {'p99 ms':>8} {'max ms':>8} "
          f"{'x floor':>8}")
    for name, s in rows.items():
        print(f"{name:<28} {s['median_ms']:10.3f} {s['p99_ms']:8.3f} {s['max_ms']:8.3f} "
              f"{s['median_ms'] / floor:8.2f}")
    print(f"targets: median <= {TARGET_MEDIAN_MS} ms, p99 <= {TARGET_P99_MS} ms -> "
          f"{'pass' if report['pass'] else 'FAIL'} (failed calls: {failures})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
