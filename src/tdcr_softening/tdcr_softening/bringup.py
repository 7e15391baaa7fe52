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
import importlib
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from tdcr_msgs_py.msg import SofteningCommand, SofteningState, StabilityMargin
from tdcr_msgs_py.srv import SetSofteningCommand

BIN = Path(sys.executable).parent
DEMO = ((-math.pi / 4, 10.0), (-math.pi / 4, 8.0), (-math.pi / 4, 6.0))  # (theta_d, K_yy N/m)


def angle_of(pose: PoseStamped) -> float:
    q = pose.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


@dataclass
class Live:
    setpoint: tuple[float, float] | None = None
    measured: list = field(default_factory=list)  # (t, t1, t2)
    predicted_tip: float | None = None
    measured_tip: list = field(default_factory=list)  # (t, theta)
    margin: float | None = None
    stable: bool | None = None
    state: SofteningState | None = None
    controller_mode: float | None = None  # tension_controller ~/state data[1]


PACKAGE_OF = {"driver_node": "tdcr_driver", "simulator_node": "tdcr_driver",
              "tension_controller": "tdcr_driver", "model_node": "tdcr_model",
              "softening_node": "tdcr_softening", "tdcr_record": "tdcr_softening"}


def find_executable(name: str) -> Path | None:
    """A node's executable: next to this Python (venv), on PATH, or where colcon installs it
    (<prefix>/lib/<package>/<name>, found through the ament index)."""
    for candidate in (BIN / name, shutil.which(name)):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    try:
        from ament_index_python.packages import get_package_prefix

        path = Path(get_package_prefix(PACKAGE_OF[name])) / "lib" / PACKAGE_OF[name] / name
    except (ImportError, LookupError, OSError):  # no ament index (a plain venv)
        return None
    return path if path.is_file() else None


def config_file(name: str, package: str = "tdcr_softening") -> Path:
    """An installed config file: <prefix>/share/<package>/config/<name> (the ament index on a
    ROS install, this Python's prefix in a venv)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(package)) / "config" / name
        if path.is_file():
            return path
    except (ImportError, LookupError, OSError):  # no ament index (a plain venv)
        pass
    path = Path(sys.prefix) / "share" / package / "config" / name
    if not path.is_file():
        raise SystemExit(f"tdcr_rig: cannot find {name} of {package} (looked in {path})")
    return path


def _processes(args, env) -> list[tuple[str, list[str]]]:
    ros = ["--ros-args", "--log-level", "warn"]
    # the one stability limit: the same file for the controller's guard and the softening node
    limit = ["--params-file", str(args.limit_file)]
    hw = (["driver_node", *ros, "-p", f"port:={args.port}"] if args.rig
          else ["simulator_node", *ros, "-p", f"time_scale:={args.time_scale}",
                "-p", "design.friction_coefficient:=0.0"])
    procs = [("hardware", hw),
             ("controller", ["tension_controller", *ros, *limit]),
             ("model", ["model_node", *ros, "-p", "design.friction_coefficient:=0.0"]),
             ("softening", ["softening_node", *ros, *limit,
                            "-p", "design.friction_coefficient:=0.0"])]
    if not args.no_record:
        procs.append(("recorder", ["tdcr_record", "-o", str(args.out)]))
    return procs


def _start(procs, env, log_dir: Path):
    running = []
    for name, cmd in procs:
        exe = find_executable(cmd[0])
        if exe is None:
            raise SystemExit(f"tdcr_rig: cannot find the executable {cmd[0]}")
        log = open(log_dir / f"{name}.log", "w")  # closed in _stop
        running.append((name, subprocess.Popen([str(exe), *cmd[1:]], env=env, stdout=log,
                                               stderr=subprocess.STDOUT), log))
    return running


def _stop(running) -> None:
    for _, p, _ in reversed(running):
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 10.0
    for _, p, log in reversed(running):
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        log.close()


#: the node class of each executable, for ``--one-process`` (module, class)
NODE_CLASSES = {"simulator_node": ("tdcr_driver.nodes.simulator_node", "SimulatorNode"),
                "driver_node": ("tdcr_driver.nodes.driver_node", "DriverNode"),
                "tension_controller": ("tdcr_driver.nodes.tension_controller_node",
                                       "TensionControllerNode"),
                "model_node": ("tdcr_model.nodes.model_node", "ModelNode"),
                "softening_node": ("tdcr_softening.nodes.softening_node", "SofteningNode"),
                "tdcr_record": ("tdcr_softening.nodes.recorder_node", "RecorderNode")}


#: Python's thread switch interval in ``--one-process`` (s): see OneProcessGraph
GIL_SWITCH_INTERVAL_S = 0.0005


class OneProcessGraph:
    """The graph's nodes composed in this process: each built by the constructor its own
    ``main()`` uses, with the same arguments (``cli_args``: ``--ros-args`` of that process; the
    recorder's ``-o`` as its ``output`` parameter), all on one MultiThreadedExecutor spun in a
    background thread (each node keeps its callbacks in its own groups, so one node's long
    callback, e.g. a K(T_d) curve, does not stop the controller's loop)."""

    def __init__(self, procs):
        self.nodes: list[tuple[str, object]] = []
        self.error: BaseException | None = None
        try:
            for name, cmd in procs:
                module, cls = NODE_CLASSES[cmd[0]]
                node_class = getattr(importlib.import_module(module), cls)
                if cmd[0] == "tdcr_record":
                    out = cmd[cmd.index("-o") + 1]
                    node = node_class(parameter_overrides=[Parameter("output", value=out)])
                else:
                    node = node_class(cli_args=cmd[1:])
                self.nodes.append((name, node))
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
        self._thread = threading.Thread(target=self._spin, name="tdcr_rig graph", daemon=True)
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
        self._thread.join(timeout=10.0)
        self._drain(timeout_s=10.0)
        self.executor.shutdown(timeout_sec=10.0)
        self._destroy()
        if self.error is not None:
            print(f"tdcr_rig: the graph's executor stopped with {self.error!r}",
                  file=sys.stderr)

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
        for _name, node in reversed(self.nodes):
            if hasattr(node, "close"):  # the recorder: a readable bag
                counts = node.close()
                print(f"tdcr_rig: bag {node.bag_path} closed: {sum(counts.values())} messages "
                      f"on {len(counts)} topics")
            if hasattr(node, "shutdown_hardware"):  # the driver: motors released, link closed
                node.shutdown_hardware()
            node.destroy_node()
        self.nodes = []


def _call(node, ex, client, request, timeout=30.0):
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    fut = client.call_async(request)
    t0 = time.monotonic()
    while not fut.done() and time.monotonic() - t0 < timeout:
        ex.spin_once(timeout_sec=0.05)
    return fut.result() if fut.done() else None


def run(args) -> int:
    env = dict(os.environ)
    log_dir = Path(args.logs)
    log_dir.mkdir(parents=True, exist_ok=True)
    procs = _processes(args, env)
    running, graph = [], None
    # Ctrl-C / SIGTERM raise KeyboardInterrupt here and leave the context valid (rclpy's own
    # handler would shut it down first), so the emergency stop below still reaches the
    # controller and every node is stopped
    signal.signal(signal.SIGTERM, _interrupt)
    if args.one_process:
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        try:
            graph = OneProcessGraph(procs)
        except BaseException:
            rclpy.try_shutdown()
            raise
    else:
        running = _start(procs, env, log_dir)
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("tdcr_rig")
    ex = rclpy.executors.SingleThreadedExecutor()
    ex.add_node(node)
    live = Live()
    reliable = QoSProfile(depth=50)
    node.create_subscription(JointState, "/tdcr/tendon_tensions", lambda m: live.measured.append(
        (time.monotonic(), *m.effort[:2])), qos_profile_sensor_data)
    node.create_subscription(JointState, "/tdcr/tension_setpoints",
                             lambda m: setattr(live, "setpoint", tuple(m.effort[:2])), reliable)
    node.create_subscription(PoseStamped, "/tdcr/predicted_tip",
                             lambda m: setattr(live, "predicted_tip", angle_of(m)), reliable)
    node.create_subscription(PoseStamped, "/tdcr/measured_tip", lambda m: live.measured_tip.append(
        (time.monotonic(), angle_of(m))), reliable)

    def on_margin(m):
        live.margin, live.stable = m.margin, m.stable

    node.create_subscription(StabilityMargin, "/tdcr/stability_margin", on_margin, reliable)
    node.create_subscription(SofteningState, "/tdcr/softening/state",
                             lambda m: setattr(live, "state", m), reliable)
    node.create_subscription(Float64MultiArray, "/tdcr/tension_controller/state",
                             lambda m: setattr(live, "controller_mode", m.data[1]), reliable)
    enable = node.create_client(SetBool, "/tdcr/tension_controller/enable")
    estop = node.create_client(Trigger, "/tdcr/tension_controller/emergency_stop")
    command = node.create_client(SetSofteningCommand, "/tdcr/softening/set_command")
    summary = []
    stopped_by_user = False
    try:
        where = ("in this process (--one-process; node logs on stderr)" if graph else
                 f"logs in {log_dir}")
        print(f"tdcr_rig: {'rig (driver)' if args.rig else 'simulator'} graph started {where}"
              f"{'' if args.no_record else f', bag {args.out}'}")
        # the controller starts by itself (wiring check, pretension); a start-up disturbed by
        # the load of five processes starting together (a stale measurement, a transient on
        # the other tendon) ends in FAULT: start it again once everything runs
        if not enable.wait_for_service(timeout_sec=60.0):
            print("tdcr_rig: the tension controller did not come up", file=sys.stderr)
            return 1
        if not _controller_running(node, ex, enable, live):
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
            res = _call(node, ex, command, req)
            if res is None or not res.success:
                print(f"tdcr_rig: command K_yy = {k} N/m rejected: "
                      f"{'no answer' if res is None else res.message}")
                continue
            target = (res.tension_1, res.tension_2)
            t_cmd = time.monotonic()
            next_print = t_cmd
            while True:
                ex.spin_once(timeout_sec=0.02)
                now = time.monotonic()
                if now >= next_print:
                    _print_row(now - t_start, live)
                    next_print += 1.0
                settled = (live.setpoint is not None
                           and max(abs(a - b) for a, b in zip(live.setpoint, target,
                                                              strict=True)) < 1e-6)
                if settled and now - t_cmd > args.hold + 1.0:
                    if _tracking_settled(live, target, now, args.hold):
                        break
                if now - t_cmd > args.timeout:
                    print(f"tdcr_rig: K_yy = {k} N/m did not settle within {args.timeout} s")
                    break
            summary.append(_summarise(theta, k, res, live, time.monotonic(), args.hold))
    except KeyboardInterrupt:
        stopped_by_user = True
    finally:
        released = _call(node, ex, estop, Trigger.Request(), timeout=5.0)  # motors released
        print("tdcr_rig: motors released (emergency stop)" if released and released.success
              else "tdcr_rig: the emergency stop was not answered", file=sys.stderr)
        ex.shutdown()
        node.destroy_node()
        if graph is not None:
            graph.stop()
        rclpy.try_shutdown()
        _stop(running)
    _print_summary(summary, args)
    return 130 if stopped_by_user else (0 if len(summary) == args.steps else 1)


MODE_RUNNING, MODE_FAULT = 2.0, 3.0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _controller_running(node, ex, enable, live: Live, attempts: int = 3,
                        timeout_s: float = 30.0) -> bool:
    for attempt in range(attempts + 1):
        t0 = time.monotonic()
        # after a restart, states of the old FAULT may still be queued: a FAULT counts only
        # once the controller has been seen out of it
        restarted = attempt == 0
        while time.monotonic() - t0 < timeout_s:
            ex.spin_once(timeout_sec=0.05)
            if live.controller_mode == MODE_RUNNING:
                return True
            if live.controller_mode == MODE_FAULT and restarted:
                break
            if live.controller_mode not in (None, MODE_FAULT):
                restarted = True
        if attempt < attempts:
            print(f"tdcr_rig: controller start-up failed, restarting it ({attempt + 1}/"
                  f"{attempts})")
            live.controller_mode = None
            time.sleep(1.0)
            _call(node, ex, enable, SetBool.Request(data=True), timeout=10.0)
    return False


def _print_row(t, live: Live) -> None:
    sp = live.setpoint or (math.nan, math.nan)
    me = live.measured[-1][1:] if live.measured else (math.nan, math.nan)
    th_m = live.measured_tip[-1][1] if live.measured_tip else math.nan
    th_p = live.predicted_tip if live.predicted_tip is not None else math.nan
    active = live.state is not None and live.state.active
    k, kxx, kyy = ((live.state.predicted_stiffness, live.state.predicted_stiffness_xx,
                    live.state.predicted_stiffness_yy) if active else (math.nan,) * 3)
    margin = live.margin if live.margin is not None else math.nan
    print(f"{t:6.1f} {sp[0]:7.3f} {sp[1]:7.3f} {me[0]:8.3f} {me[1]:8.3f} {th_p:8.4f} "
          f"{th_m:8.4f} {k:7.3f} {kxx:7.3f} {kyy:7.3f} {margin:7.3f} {live.stable}", flush=True)


def _window(samples, now, seconds):
    return [s for s in samples if now - s[0] <= seconds]


#: a step has settled when the mean tension over the hold window is this close to the setpoint
SETTLED_N = 0.03


def _tracking_settled(live: Live, target, now, hold) -> bool:
    w = _window(live.measured, now, hold)
    if len(w) < 10:
        return False
    return all(abs(statistics.fmean(s[i + 1] for s in w) - target[i]) < SETTLED_N
               for i in (0, 1))


def _summarise(theta, k, res, live: Live, now, hold) -> dict:
    w = _window(live.measured, now, hold)
    tips = [s[1] for s in _window(live.measured_tip, now, hold)]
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
    args.limit_file = Path(args.limit_file) if args.limit_file else \
        config_file("stability_limit.yaml")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    args.out = Path(args.out or Path("runs") / f"tdcr_rig_{stamp}")
    if not args.no_record:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    args.logs = args.logs or str(Path(os.environ.get("TMPDIR", "/tmp")) / f"tdcr_rig_{stamp}")
    return run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
