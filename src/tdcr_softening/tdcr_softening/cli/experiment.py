"""``tdcr_experiment stiffness``: the scripted stiffness experiment of Sec. V.C (Fig. 16-18).

    tdcr_experiment stiffness                          # simulator: starts the graph itself
    tdcr_experiment stiffness --rig --port /dev/ttyACM0  # the rig: prompts to hang the weights
    tdcr_experiment stiffness --attach [--rig]         # a graph that is already running
    tdcr_experiment stiffness --tensions min 13 17 --trials 3 --plot fig18.png --json out.json

At theta_d (default -pi/4) and each total tension (default ``min 13 17``; ``min`` = the
planner's minimum feasible total tension at theta_d plus ``--min-margin``), per repetition:
command the configuration through the softening node (MODE_TOTAL_TENSION), wait until the
setpoints have arrived and the measured tensions track them, publish a zero ``tip_force``
(unloaded reference), then hang the weights (default 2, 5, 7, 10, 12, 15 g) one by one pulling
along ``--direction`` (default -y0), each held ``--settle`` + ``--window`` seconds (longer while
the tensions still recover from the load), take the weight off and return to the straight robot.
On the simulator the published ``tip_force`` is the load (the simulator applies it); on the rig
the operator is prompted ("hang 5 g, press Enter") and the same message is published as the
record. Everything goes into a rosbag2 folder (default ``runs/stiffness_<time>``, the recorder
``tdcr_record``); at the end the bag is closed and analysed
(:func:`tdcr_softening.experiment.stiffness.analyse_stiffness`): measured K per total tension
with its 95 % interval and R^2, the nonlinear model prediction at the same loads with the
tensions held, the error in %, and the linearised prediction.

Ctrl-C (or SIGTERM) at any time: the tip force is released (a zero ``tip_force``), the motors
are released (the controller's emergency stop), the bag is closed, the processes the script
started are stopped; exit code 130. Exit code 1 when the experiment could not run (the
controller is not running, the softening node rejected a command: its message is printed, a
configuration did not settle), 2 for a bad argument.

The graph is the one of ``tdcr_rig`` (:func:`tdcr_model.graph.rig_graph`); the processes are
started in their own session, so a Ctrl-C in the terminal reaches only this script, which then
stops them in order (motors first, the recorder last).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import signal
import sys
import time
from pathlib import Path

import rclpy
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.srv import GetParameters
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions

from tdcr_model.cli_support import finite, nonnegative, positive, positive_integer
from tdcr_model.design import PRESETS, RobotDesign
from tdcr_model.graph import NAMESPACE, NODES, rig_graph
from tdcr_model.ros_params import DESIGN_PREFIX, design_parameter_names
from tdcr_msgs_py.msg import SofteningCommand
from tdcr_msgs_py.srv import SetSofteningCommand

from ..experiment.protocol import (
    DEFAULT_DIRECTION_RAD,
    DEFAULT_THETA_D,
    DEFAULT_TOTALS,
    MIN_MARGIN_N,
    STRAIGHT_TOTAL_N,
    Configure,
    ExperimentPlan,
    Load,
    Straight,
    Unload,
    experiment_steps,
    feasible_curve,
    resolve_totals,
)
from ..experiment.stiffness import PAPER_WEIGHTS_G
from .graph import MODE_RUNNING, GraphClient, GraphError, GraphProcesses, interrupt_on_sigterm

PROG = "tdcr_experiment"
NS = f"/{NAMESPACE}"
FRAME_ID = "tdcr_base"
#: Extra time a load is held beyond settle + window (s), so receive-time jitter at the
#: recorder never makes a segment shorter than the analysis needs.
HOLD_MARGIN_S = 0.2
#: A configuration has settled when the measured tensions' means over ``TRACK_WINDOW_S`` are
#: within ``TRACK_TOL_N`` of the setpoints (tdcr_rig uses the same tolerance).
TRACK_TOL_N = 0.03
TRACK_WINDOW_S = 0.5
#: A load has settled when, over the measurement window, they are within ``HOLD_TOL_N``: the
#: tip moves 40-70 mm per N of differential tension at theta_d = -pi/4 (9-17 N), so 0.03 N
#: left 1-2 mm of the tensions' recovery from the load in the 15 g displacements (-4 % in K at
#: 17 N); 0.01 N leaves < 0.7 mm. The mean of 100 readings (1 s at 100 Hz, 0.05 N noise) is
#: known to ~0.005 N.
HOLD_TOL_N = 0.01
#: ... and the tip has stopped: the means of the window's halves differ by less than this (m).
#: Near the stability limit (17 N) the tensions' recovery oscillates slowly: their mean over
#: the window can match the setpoints while the tip still moves 3-5 mm within it. The tip
#: wanders with the tensions' noise (0.3-1.4 mm standard deviation over a 1 s window at 17 N
#: on the simulator): 0.3 mm held loads there for up to 17 s, 0.5 mm is above that noise.
DRIFT_TOL_M = 5e-4
#: The experiment runs friction off (as tdcr_rig's demo).
FRICTION_OFF = {"design.friction_coefficient": 0.0}
#: The recorder's name when attached to a graph (which may have a recorder of its own).
ATTACHED_RECORDER = "stiffness_recorder"


class ExperimentAbortError(Exception):
    """The experiment cannot go on (exit code 1); the message says why."""


def _say(*parts, **kw) -> None:
    print(f"{PROG}:", *parts, flush=True, **kw)


# ---------------------------------------------------------------------------- processes
def _graph(args) -> list:
    """The nodes to start: tdcr_rig's graph (simulator or driver, controller, model,
    softening node, recorder) or, with --attach, the recorder alone (under its own name)."""
    recorder = {"output": str(args.bag)}
    if args.attach:
        return [NODES["recorder"].renamed(ATTACHED_RECORDER).with_parameter_map(recorder)]
    hardware = {"port": args.port} if args.rig else {**FRICTION_OFF, "seed": args.seed}
    return rig_graph("driver" if args.rig else "simulator", parameters={
        "hardware": hardware, "controller": FRICTION_OFF, "model": FRICTION_OFF,
        "softening": {**FRICTION_OFF, "ramp_rate_n_per_s": args.ramp_rate},
        "recorder": recorder})


# ---------------------------------------------------------------------------- the script's node
class _Session(GraphClient):
    """The script's node: the graph client plus the tip force and the softening node's
    parameters."""

    def __init__(self, args):
        super().__init__("stiffness_experiment", namespace=NS)
        self.args = args
        self.pub_force = self.node.create_publisher(WrenchStamped, f"{NS}/tip_force",
                                                    QoSProfile(depth=10))
        self.softening_params = self.node.create_client(GetParameters,
                                                        f"{NS}/softening/get_parameters")
        self.force = (0.0, 0.0)

    def publish_force(self, force: tuple[float, float]) -> None:
        msg = WrenchStamped()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = FRAME_ID
        msg.wrench.force.x, msg.wrench.force.y = float(force[0]), float(force[1])
        self.pub_force.publish(msg)
        self.force = (float(force[0]), float(force[1]))

    def settled(self, target, window_s: float = TRACK_WINDOW_S, tol_n: float | None = None,
                ) -> bool:
        return self.tracking(target, window_s, self.args.track_tol if tol_n is None else tol_n)

    def recorder_ready(self, recorder: str, topics, timeout_s: float) -> list[str]:
        """Wait until the recorder subscribes to every topic; the topics it has not."""
        deadline = time.monotonic() + timeout_s
        while True:
            missing = [t for t in topics
                       if not any(i.node_name == recorder
                                  for i in self.node.get_subscriptions_info_by_topic(t))]
            if not missing or time.monotonic() > deadline:
                return missing
            self.spin_for(0.1)

    def design(self) -> tuple[RobotDesign, float, str]:
        """The softening node's design, stability margin and friction sign (what it plans
        with), read through its parameter service; the margin in force is the one its state
        reports (the controller's, which the node follows) once a state has arrived."""
        names = [*design_parameter_names(), "limits.critical_margin", "allow_beyond_critical",
                 "friction"]
        res = self.call(self.softening_params, GetParameters.Request(names=names), 15.0)
        if res is None or len(res.values) != len(names):
            raise ExperimentAbortError(f"the softening node ({NS}/softening) did not answer "
                                       "get_parameters: is it running?")
        values = dict(zip(names, (parameter_value_to_python(v) for v in res.values),
                          strict=True))
        design = RobotDesign.from_mapping({n[len(DESIGN_PREFIX):]: v for n, v in values.items()
                                           if n.startswith(DESIGN_PREFIX)})
        margin = float(values["limits.critical_margin"])
        state = self.live.state
        if state is not None and state.total_tension_limit > 0:
            margin = state.total_tension_limit / design.critical_tension_n
        if values["allow_beyond_critical"]:
            margin = 1.5
        return design, margin, str(values["friction"])


# ---------------------------------------------------------------------------- the steps
class _Runner:
    def __init__(self, session: _Session, plan: ExperimentPlan, args):
        self.s = session
        self.plan = plan
        self.args = args
        self.t0 = time.monotonic()

    def log(self, text: str) -> None:
        _say(f"[{time.monotonic() - self.t0:7.1f} s] {text}")

    def prompt(self, text: str) -> None:
        """On the rig: ask the operator and wait for Enter, spinning meanwhile."""
        print(f"{PROG}: >>> {text}, then press Enter", flush=True)
        while True:
            ready, _, _ = select.select([sys.stdin], [], [], 0.05)
            self.s.ex.spin_once(timeout_sec=0.0)
            if ready:
                if not sys.stdin.readline():
                    raise ExperimentAbortError("stdin closed while waiting for the operator")
                return

    def _check_controller(self, what: str) -> None:
        mode = self.s.live.controller_mode
        if mode is not None and mode != MODE_RUNNING:
            raise ExperimentAbortError(f"{what}: the tension controller left RUNNING (mode "
                                       f"{mode:g}); see its log")

    def configure(self, theta_d: float, total: float, what: str) -> tuple[float, float]:
        req = SetSofteningCommand.Request(command=SofteningCommand(
            tip_angle=float(theta_d), mode=SofteningCommand.MODE_TOTAL_TENSION,
            total_tension=float(total), stiffness_direction=math.pi / 2))
        res = self.s.call(self.s.command, req)
        if res is None:
            raise ExperimentAbortError(f"{what}: the softening node did not answer set_command")
        if not res.success:
            raise ExperimentAbortError(f"{what}: command rejected by the softening node: "
                                  f"{res.message}")
        target = (res.tension_1, res.tension_2)
        t_cmd = time.monotonic()
        while True:
            self.s.spin_for(0.05)
            self._check_controller(what)
            sp = self.s.live.setpoint
            arrived = sp is not None and max(abs(a - b) for a, b in
                                             zip(sp, target, strict=True)) < 1e-6
            if arrived and self.s.settled(target):
                break
            if time.monotonic() - t_cmd > self.args.timeout:
                raise ExperimentAbortError(f"{what}: not settled within {self.args.timeout:g} s "
                                      f"(setpoints {sp}, target {target})")
        self.log(f"{what}: T1 = {target[0]:.3f} N, T2 = {target[1]:.3f} N settled after "
                 f"{time.monotonic() - t_cmd:.1f} s")
        return target

    def hold(self, target) -> float:
        """Hold a load: settle + window + margin, longer (up to --timeout) while the measured
        tensions have not recovered from the load change over the window or the tip still
        moves; the time held (s)."""
        t_start = time.monotonic()
        self.s.spin_for(self.plan.hold_s + HOLD_MARGIN_S)
        while True:
            self._check_controller("under load")
            drift = self.s.tip_drift(self.plan.window_s)
            if (self.s.settled(target, self.plan.window_s, self.args.hold_tol)
                    and drift < self.args.drift_tol * 1e-3):
                break
            if time.monotonic() - t_start > self.args.timeout:
                self.log(f"warning: tensions off their setpoints {target} after "
                         f"{self.args.timeout:g} s under load; going on")
                break
            self.s.spin_for(0.1)
        return time.monotonic() - t_start

    def _tip(self) -> str:
        tip = self.s.live.tip
        return f"; tip ({tip[0] * 1e3:.2f}, {tip[1] * 1e3:.2f}) mm" if tip else ""

    def run(self) -> None:
        rig = self.args.rig
        target = None
        for step in experiment_steps(self.plan):
            if isinstance(step, Configure):
                target = self.configure(step.theta_d, step.total_tension_n,
                                        f"T_t = {step.total_tension_n:.3f} N, trial "
                                        f"{step.trial}/{self.plan.trials}")
            elif isinstance(step, Unload):
                if not step.reference and rig:
                    self.prompt("take the weight off")
                self.s.publish_force((0.0, 0.0))
                if step.reference:
                    held = self.hold(target)
                    self.log(f"unloaded reference, held {held:.1f} s{self._tip()}")
            elif isinstance(step, Load):
                if rig:
                    self.prompt(f"hang {step.mass_g:g} g")
                self.s.publish_force(step.force_n)
                held = self.hold(target)
                self.log(f"{step.mass_g:g} g ({math.hypot(*step.force_n):.4f} N), held "
                         f"{held:.1f} s{self._tip()}")
            elif isinstance(step, Straight):
                self.configure(0.0, step.total_tension_n, "straight")
                self.s.spin_for(step.hold_s)


# ---------------------------------------------------------------------------- main
def _report(args) -> int:
    from tdcr_model.cli_support import jsonable

    from ..bag import RecordingError
    from ..experiment.data import ExperimentError, read_experiment
    from ..experiment.stiffness import analyse_stiffness
    from .analyze import stiffness_table

    try:
        data = read_experiment(args.bag)
        result = analyse_stiffness(data, design=args.design,
                                   window_s=args.window, settle_s=args.settle)
    except (ExperimentError, RecordingError, ValueError) as exc:
        _say(f"analysis of {args.bag} failed: {exc}", file=sys.stderr)
        return 1
    print("\n".join(["", "stiffness along the force (K = 1 / slope of displacement vs force; "
                     "K_pred: nonlinear model, same loads, tensions held; K_lin: linearised)",
                     *stiffness_table(result)]), flush=True)
    if args.plot:
        from ..experiment.plots import plot_stiffness

        plot_stiffness(result, args.plot, title=f"theta_d = {args.theta:.4f} rad")
        _say(f"wrote {args.plot}")
    if args.json:
        text = json.dumps(jsonable({"settings": _settings(args), **result.as_dict()}))
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
            _say(f"wrote {args.json}")
    return 0


def _settings(args) -> dict:
    return {"theta_d": args.theta, "tensions": list(args.tensions), "totals_n": args.totals,
            "weights_g": list(args.weights), "direction_rad": args.direction,
            "trials": args.trials, "settle_s": args.settle, "window_s": args.window,
            "rig": args.rig, "attach": args.attach, "bag": str(args.bag)}


def run(args) -> int:
    log_dir = Path(args.logs)
    log_dir.mkdir(parents=True, exist_ok=True)
    args.bag.parent.mkdir(parents=True, exist_ok=True)
    old_term = interrupt_on_sigterm()
    processes, session, interrupted, code = None, None, False, 1
    try:
        # the context stays valid on Ctrl-C (rclpy's handler would shut it down first), so
        # the tip force and the emergency stop still reach the graph
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        try:
            processes = GraphProcesses(_graph(args), log_dir)
        except GraphError as exc:
            raise ExperimentAbortError(str(exc)) from None
        session = _Session(args)
        where = "rig (driver)" if args.rig else "simulator"
        _say(f"{'attached to the running graph' if args.attach else where + ' graph started'}"
             f"; bag {args.bag}; logs in {log_dir}")
        if not session.enable.wait_for_service(timeout_sec=60.0):
            raise ExperimentAbortError("the tension controller did not come up "
                                  f"({NS}/tension_controller/enable)")
        ok = (session.controller_already_running() if args.attach
              else session.controller_running())
        if not ok and args.attach:
            raise ExperimentAbortError("the tension controller is not RUNNING (mode "
                                  f"{session.live.controller_mode}): enable it "
                                  f"({NS}/tension_controller/enable) and run again")
        if not ok:
            raise ExperimentAbortError("the tension controller did not finish its start-up (mode "
                                  f"{session.live.controller_mode}); see "
                                  f"{log_dir / 'controller.log'}")
        design, margin, friction = session.design()
        curve = feasible_curve(design, args.theta, margin, friction)
        try:
            args.totals = resolve_totals(args.tensions, curve, args.min_margin)
        except ValueError as exc:
            raise ExperimentAbortError(str(exc)) from None
        plan = ExperimentPlan(theta_d=args.theta, totals_n=tuple(args.totals),
                              weights_g=tuple(args.weights), direction_rad=args.direction,
                              trials=args.trials, settle_s=args.settle, window_s=args.window,
                              straight_total_n=args.straight_tension,
                              straight_hold_s=args.straight_hold)
        rec = ATTACHED_RECORDER if args.attach else NODES["recorder"].name
        missing = session.recorder_ready(rec, [f"{NS}/{t}" for t in (
            "tip_force", "measured_tip", "tension_setpoints")], timeout_s=30.0)
        if missing:
            raise ExperimentAbortError(f"the recorder does not record {', '.join(missing)}; see "
                                  f"{log_dir / 'recorder.log'}")
        _say(f"theta_d = {args.theta:.4f} rad; total tensions "
             + ", ".join(f"{t:.3f}" for t in args.totals)
             + f" N (minimum feasible {curve.t_min:.3f} N, limit {curve.t_max:.3f} N); "
             f"weights {', '.join(f'{w:g}' for w in sorted(args.weights))} g along "
             f"{args.direction:.4f} rad; {args.trials} trial(s); hold {args.settle:g} + "
             f"{args.window:g} s")
        _Runner(session, plan, args).run()
        code = 0
    except KeyboardInterrupt:
        interrupted = True
        _say("interrupted: releasing the tip force and the motors, closing the bag",
             file=sys.stderr)
    except ExperimentAbortError as exc:
        _say(f"error: {exc}", file=sys.stderr)
    finally:
        if session is not None:
            try:
                loaded = session.force != (0.0, 0.0)
                if loaded or interrupted:
                    session.publish_force((0.0, 0.0))  # the tip force released
                    if args.rig and loaded:
                        _say("take the weight off the tip", file=sys.stderr)
                if not args.attach or interrupted or code != 0:
                    _say("motors released (emergency stop)" if session.emergency_stop() else
                         "the emergency stop was not answered", file=sys.stderr)
                session.spin_for(0.3)  # the last messages reach the recorder
            except KeyboardInterrupt:
                pass
            session.close()
        rclpy.try_shutdown()
        if processes is not None:
            processes.stop()  # the recorder closes the bag
        signal.signal(signal.SIGTERM, old_term)
    if interrupted:
        _say(f"bag {args.bag} closed (analyse it: tdcr_analyze stiffness {args.bag})",
             file=sys.stderr)
        return 130
    if code != 0:
        return code
    return _report(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="experiment", required=True)
    s = sub.add_parser("stiffness", help="tip stiffness vs total tension (Sec. V.C, Fig. 18)",
                       description="The stiffness experiment of Sec. V.C: weights at the tip "
                                   "at several total tensions, K from displacement vs force.")
    g = s.add_argument_group("where")
    g.add_argument("--rig", action="store_true",
                   help="the real rig (driver): the operator hangs the weights when prompted")
    g.add_argument("--port", default="/dev/ttyACM0", help="serial port of the Arduino (--rig)")
    g.add_argument("--attach", action="store_true",
                   help="use the graph already running (start only a recorder)")
    g.add_argument("--seed", type=int, default=0, help="simulator sensor-noise seed")
    e = s.add_argument_group("experiment")
    e.add_argument("--theta", type=finite, default=DEFAULT_THETA_D,
                   help="tip angle theta_d (rad, default -pi/4)")
    e.add_argument("--tensions", nargs="+", default=list(DEFAULT_TOTALS), metavar="T",
                   help="total tensions (N): numbers, 'min' (the minimum feasible at theta_d "
                        "+ --min-margin) or 'min+X' (default: min 13 17)")
    e.add_argument("--min-margin", type=nonnegative, default=MIN_MARGIN_N,
                   help=f"added to the minimum feasible total tension (N, default "
                        f"{MIN_MARGIN_N})")
    e.add_argument("--weights", type=positive, nargs="+", default=list(PAPER_WEIGHTS_G),
                   metavar="G", help="masses hung at the tip (g, default 2 5 7 10 12 15)")
    e.add_argument("--direction", type=finite, default=DEFAULT_DIRECTION_RAD,
                   help="direction of the weights' pull in tdcr_base (rad, default -pi/2 = "
                        "-y0)")
    e.add_argument("--trials", type=positive_integer, default=3,
                   help="repetitions per total tension (default 3)")
    e.add_argument("--settle", type=nonnegative, default=2.0,
                   help="settling time after each load change (s, default 2)")
    e.add_argument("--window", type=positive, default=2.0,
                   help="measurement window averaged per load (s, default 2)")
    e.add_argument("--straight-tension", type=nonnegative, default=STRAIGHT_TOTAL_N,
                   help=f"total tension of the straight robot between repetitions (N, "
                        f"default {STRAIGHT_TOTAL_N})")
    e.add_argument("--straight-hold", type=nonnegative, default=1.0,
                   help="time held straight between repetitions (s, default 1)")
    e.add_argument("--ramp-rate", type=positive, default=5.0,
                   help="softening node's setpoint ramp rate when the script starts the "
                        "graph (N/s per tendon, default 5)")
    e.add_argument("--track-tol", type=positive, default=TRACK_TOL_N,
                   help="a configuration or a load has settled when the mean measured "
                        f"tensions are this close to the setpoints (N, default {TRACK_TOL_N})")
    e.add_argument("--hold-tol", type=positive, default=HOLD_TOL_N,
                   help="a load is held beyond settle + window until the mean measured "
                        f"tensions over the window are this close (N, default {HOLD_TOL_N})")
    e.add_argument("--drift-tol", type=positive, default=DRIFT_TOL_M * 1e3,
                   help="... and until the tip moves less than this within the window (mm, "
                        f"default {DRIFT_TOL_M * 1e3:g})")
    e.add_argument("--timeout", type=positive, default=40.0,
                   help="time allowed for a configuration to settle (s, default 40)")
    o = s.add_argument_group("output")
    o.add_argument("--bag", default=None,
                   help="bag folder to create (default runs/stiffness_<time>)")
    o.add_argument("--logs", default=None, help="folder for the nodes' logs")
    o.add_argument("--design", choices=sorted(PRESETS),
                   help="design preset for the model comparison (default: the bag's "
                        "parameter snapshot)")
    o.add_argument("--plot", metavar="PNG", help="write the Fig. 18-like figure")
    o.add_argument("--json", metavar="PATH",
                   help="write the settings and the analysis as JSON ('-': stdout)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    args.bag = Path(args.bag or Path("runs") / f"stiffness_{stamp}")
    if args.bag.exists():
        print(f"{PROG}: error: the bag folder {args.bag} exists already", file=sys.stderr)
        return 2
    args.logs = args.logs or str(Path(os.environ.get("TMPDIR", "/tmp"))
                                 / f"tdcr_experiment_{stamp}")
    args.totals = []
    return run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
