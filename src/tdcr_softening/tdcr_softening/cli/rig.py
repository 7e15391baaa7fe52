"""``tdcr_rig``: the whole graph with one command, a demo sequence, a live table and a summary.

    tdcr_rig                      # simulator (no hardware), demo, summary, stops by itself
    tdcr_rig --rig --port /dev/ttyACM0
    tdcr_rig --no-record --hold 4
    tdcr_rig --one-process        # all nodes composed in this process

Starts, each in its own process: the simulator (or with ``--rig`` the driver), the tension
controller, the model node, the softening node and the recorder (a rosbag2 folder of the run).
With ``--one-process`` the same nodes (same constructors, same parameters) are composed in this
process on one MultiThreadedExecutor instead; the driver, a lifecycle node, configures and
activates itself as in its own process (its ``autostart``).
Then it sends the demo: theta_d = -pi/4 at three stiffness levels as in the paper's Sec. V.C,
waits for each to settle, prints a line per second (setpoints, measured tensions, predicted and
measured tip angle, predicted stiffness, stability margin) and a final summary, releases the
motors (emergency stop) and stops every process. Ctrl-C does the same at any time.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions

from tdcr_model.graph import config_path, rig_graph
from tdcr_msgs_py.msg import SofteningCommand
from tdcr_msgs_py.srv import SetSofteningCommand

from .graph import (
    HISTORY_S,
    GraphClient,
    GraphProcesses,
    Live,
    OneProcessGraph,
    interrupt_on_sigterm,
)

#: a step has settled when the mean tension over the hold window is this close to the setpoint
SETTLED_N = 0.03
DEMO = ((-math.pi / 4, 10.0), (-math.pi / 4, 8.0), (-math.pi / 4, 6.0))  # (theta_d, K_yy N/m)
#: The demo runs friction off (issue 7's acceptance): mu = 0 on every node that models it.
DEMO_PARAMETERS = {"design.friction_coefficient": 0.0}


def graph_of(args) -> list:
    """The rig graph tdcr_rig starts (:func:`tdcr_model.graph.rig_graph`)."""
    hardware = {"port": args.port} if args.rig else {"time_scale": args.time_scale}
    return rig_graph("driver" if args.rig else "simulator", record=not args.no_record,
                     parameters={"hardware": {**hardware, **DEMO_PARAMETERS},
                                 "controller": DEMO_PARAMETERS, "model": DEMO_PARAMETERS,
                                 "softening": DEMO_PARAMETERS,
                                 "recorder": {"output": str(args.out)}},
                     limit_file=args.limit_file)


def run(args) -> int:
    log_dir = Path(args.logs)
    log_dir.mkdir(parents=True, exist_ok=True)
    specs = graph_of(args)
    processes, graph = None, None
    interrupt_on_sigterm()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        if args.one_process:
            graph = OneProcessGraph(specs)
        else:
            processes = GraphProcesses(specs, log_dir)
    except BaseException:
        rclpy.try_shutdown()
        raise
    client = GraphClient("tdcr_rig", history_s=max(HISTORY_S, args.hold + 1.0))
    live = client.live
    summary = []
    stopped_by_user = False
    try:
        where = ("in this process (--one-process; node logs on stderr)" if graph else
                 f"logs in {log_dir}")
        print(f"tdcr_rig: {'rig (driver)' if args.rig else 'simulator'} graph started {where}"
              f"{'' if args.no_record else f', bag {args.out}'}")
        # the controller starts by itself (wiring check, pretension); GraphClient restarts
        # a start-up that the load of five processes starting together disturbed
        if not client.enable.wait_for_service(timeout_sec=60.0):
            print("tdcr_rig: the tension controller did not come up", file=sys.stderr)
            return 1
        if not client.controller_running():
            print("tdcr_rig: the tension controller did not finish its start-up (wiring "
                  f"check); see {log_dir / 'controller.log'}", file=sys.stderr)
            return 1
        print(f"{'t (s)':>6} {'T1 sp':>7} {'T2 sp':>7} {'T1 meas':>8} {'T2 meas':>8} "
              f"{'θ pred':>8} {'θ meas':>8} {'K pred':>7} {'K_xx':>7} {'K_yy':>7} {'margin':>7} "
              "stable")
        t_start = time.monotonic()
        for theta, k in DEMO[: args.steps]:
            req = SetSofteningCommand.Request(command=SofteningCommand(
                tip_angle=theta, mode=SofteningCommand.MODE_STIFFNESS, stiffness=k,
                stiffness_direction=math.pi / 2))
            res = client.call(client.command, req)
            if res is None or not res.success:
                print(f"tdcr_rig: command K_yy = {k} N/m rejected: "
                      f"{'no answer' if res is None else res.message}")
                continue
            target = (res.tension_1, res.tension_2)
            t_cmd = time.monotonic()
            next_print = t_cmd
            while True:
                client.ex.spin_once(timeout_sec=0.02)
                now = time.monotonic()
                if now >= next_print:
                    _print_row(now - t_start, live)
                    next_print += 1.0
                settled = (live.setpoint is not None
                           and max(abs(a - b) for a, b in zip(live.setpoint, target,
                                                              strict=True)) < 1e-6)
                if settled and now - t_cmd > args.hold + 1.0:
                    if client.tracking(target, args.hold, SETTLED_N):
                        break
                if now - t_cmd > args.timeout:
                    print(f"tdcr_rig: K_yy = {k} N/m did not settle within {args.timeout} s")
                    break
            summary.append(_summarise(theta, k, res, live, time.monotonic(), args.hold))
    except KeyboardInterrupt:
        stopped_by_user = True
    finally:
        print("tdcr_rig: motors released (emergency stop)" if client.emergency_stop()
              else "tdcr_rig: the emergency stop was not answered", file=sys.stderr)
        client.close()
        if graph is not None:
            graph.stop()
        rclpy.try_shutdown()
        if processes is not None:
            processes.stop()
    _print_summary(summary, args)
    return 130 if stopped_by_user else (0 if len(summary) == args.steps else 1)


def _print_row(t, live: Live) -> None:
    sp = live.setpoint or (math.nan, math.nan)
    me = live.measured[-1][1:] if live.measured else (math.nan, math.nan)
    th_m = live.tips[-1][3] if live.tips else math.nan
    th_p = live.predicted_tip if live.predicted_tip is not None else math.nan
    active = live.state is not None and live.state.active
    k, kxx, kyy = ((live.state.predicted_stiffness, live.state.predicted_stiffness_xx,
                    live.state.predicted_stiffness_yy) if active else (math.nan,) * 3)
    margin = live.margin if live.margin is not None else math.nan
    print(f"{t:6.1f} {sp[0]:7.3f} {sp[1]:7.3f} {me[0]:8.3f} {me[1]:8.3f} {th_p:8.4f} "
          f"{th_m:8.4f} {k:7.3f} {kxx:7.3f} {kyy:7.3f} {margin:7.3f} {live.stable}", flush=True)


def _summarise(theta, k, res, live: Live, now, hold) -> dict:
    w = live.window(live.measured, now, hold)
    tips = [s[3] for s in live.window(live.tips, now, hold)]
    return {"theta_d": theta, "k_yy": k, "t1": res.tension_1, "t2": res.tension_2,
            "t1_measured": statistics.fmean(s[1] for s in w) if w else math.nan,
            "t2_measured": statistics.fmean(s[2] for s in w) if w else math.nan,
            "theta_measured": statistics.fmean(tips) if tips else math.nan,
            "predicted_stiffness": res.predicted_stiffness,
            "k_xx": live.state.predicted_stiffness_xx if live.state else math.nan,
            "k_yy_pred": live.state.predicted_stiffness_yy if live.state else math.nan}


def _print_summary(summary, args) -> None:
    print("\nsummary (means over the last "
          f"{args.hold:g} s of each step; tip angle from the {'rig' if args.rig else 'simulator'})")
    print(f"{'θ_d (rad)':>10} {'K_yy cmd':>9} {'K pred':>8} {'T1':>7} {'T2':>7} {'T1 meas':>8} "
          f"{'T2 meas':>8} {'θ meas':>8} {'θ err (deg)':>11} {'K_xx pred':>9} {'K_yy pred':>9}")
    for s in summary:
        err = math.degrees(s["theta_measured"] - s["theta_d"])
        print(f"{s['theta_d']:10.4f} {s['k_yy']:9.2f} {s['predicted_stiffness']:8.3f} "
              f"{s['t1']:7.3f} {s['t2']:7.3f} {s['t1_measured']:8.3f} {s['t2_measured']:8.3f} "
              f"{s['theta_measured']:8.4f} {err:11.3f} {s['k_xx']:9.3f} {s['k_yy_pred']:9.3f}")
    if not summary:
        print("  (no step completed)")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="tdcr_rig", description=__doc__.splitlines()[0])
    p.add_argument("--rig", action="store_true", help="use the driver and the real rig")
    p.add_argument("--port", default="/dev/ttyACM0", help="serial port of the Arduino (--rig)")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument("--out", default=None, help="bag folder (default runs/tdcr_rig_<time>)")
    p.add_argument("--logs", default=None, help="folder for the nodes' logs")
    p.add_argument("--steps", type=int, default=len(DEMO), choices=range(1, len(DEMO) + 1),
                   help="how many demo steps to run")
    p.add_argument("--hold", type=float, default=2.0, help="seconds averaged per step")
    p.add_argument("--timeout", type=float, default=40.0, help="seconds allowed per step")
    p.add_argument("--time-scale", type=float, default=1.0, help="simulator speed-up")
    p.add_argument("--one-process", action="store_true",
                   help="compose all nodes in this process (one MultiThreadedExecutor) "
                        "instead of one process per node")
    p.add_argument("--limit-file", default=None,
                   help="parameter file of the shared stability limit, passed to the controller "
                        "and the softening node (default: tdcr_softening's "
                        "config/stability_limit.yaml)")
    args = p.parse_args(argv)
    try:
        args.limit_file = Path(args.limit_file) if args.limit_file else \
            config_path("tdcr_softening", "stability_limit.yaml")
    except FileNotFoundError as exc:
        raise SystemExit(f"tdcr_rig: {exc}") from None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    args.out = Path(args.out or Path("runs") / f"tdcr_rig_{stamp}")
    if not args.no_record:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    args.logs = args.logs or str(Path(os.environ.get("TMPDIR", "/tmp")) / f"tdcr_rig_{stamp}")
    return run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
