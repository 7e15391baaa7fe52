"""The model node in its own process, called over DDS from this one: services against the core,
bad requests, the prediction stream, diagnostics, launch file and installed interfaces."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from support.processes import ROOT, config, start, stop_all
from support.tolerances import (
    MODEL_NODE_LATENCY_S,
    NEWTON_ABS,
    NODE_VS_CORE_ABS,
    NODE_VS_CORE_REL,
    NODE_VS_CORE_STATE_ABS,
    PAPER_DIGITS_REL,
    T_BP_DECIMALS_ABS_N,
)

from tdcr_model.critical import critical_tension
from tdcr_model.design import preset
from tdcr_model.stability import stability
from tdcr_model.statics import forward_statics, inverse_statics
from tdcr_model.stiffness import tip_stiffness_at
from tdcr_msgs_py.msg import RobotDesign, StabilityMargin
from tdcr_msgs_py.srv import ForwardStatics, InverseStatics, Stability, TipStiffness

CONFIG = config("tdcr_model", "model.yaml")
TIMEOUT_S = 20.0


@pytest.fixture(scope="module")
def model_process():
    proc = start("model_node", "--ros-args", "--params-file", str(CONFIG))
    yield proc
    stop_all(proc)


@pytest.fixture(scope="module")
def client(ros_context, model_process):
    node = rclpy.create_node("model_test_client", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    clients = {name: node.create_client(t, f"/tdcr/model/{name}") for name, t in (
        ("forward_statics", ForwardStatics), ("inverse_statics", InverseStatics),
        ("stability", Stability), ("tip_stiffness", TipStiffness))}
    for name, c in clients.items():
        assert c.wait_for_service(timeout_sec=TIMEOUT_S), f"{name} not available"
        assert model_process.poll() is None
    yield node, ex, clients
    ex.shutdown()
    node.destroy_node()


def call(client, name, request):
    _, ex, clients = client
    future = clients[name].call_async(request)
    ex.spin_until_future_complete(future, timeout_sec=TIMEOUT_S)
    assert future.done(), f"{name} did not answer"
    return future.result()


def design_msg(d):
    return RobotDesign(length_m=d.length_m, num_disks=d.num_disks,
                       hole_distance_m=d.hole_distance_m, youngs_modulus_pa=d.youngs_modulus_pa,
                       second_moment_m4=d.second_moment_m4,
                       friction_coefficient=d.friction_coefficient)


# ------------------------------------------------------------------ services vs the core
@pytest.mark.parametrize(("use", "t1", "t2"), [(None, 10.0, 0.0), ("paper-1disk", 6.0, 2.0),
                                               (None, 3.0, 9.0)])
def test_forward_statics_matches_the_core(client, use, t1, t2):
    design = preset(use or "paper-2disk")
    req = ForwardStatics.Request(tension_1=t1, tension_2=t2, evaluate_stability=True)
    if use:
        req.use_design, req.design = True, design_msg(design)
    res = call(client, "forward_statics", req)
    assert res.success, res.message
    ref = forward_statics(design, t1, t2)
    cfg = res.configuration
    assert cfg.header.frame_id == "tdcr_base"
    assert cfg.tip.position.x == pytest.approx(ref.tip.x, abs=NODE_VS_CORE_ABS)
    assert cfg.tip.position.y == pytest.approx(ref.tip.y, abs=NODE_VS_CORE_ABS)
    assert cfg.tip_angle == pytest.approx(ref.tip.theta, abs=NODE_VS_CORE_ABS)
    np.testing.assert_allclose(cfg.shooting_state, ref.x, atol=NODE_VS_CORE_STATE_ABS)
    assert cfg.stability_evaluated and cfg.stable == stability(design, ref).stable
    assert len(cfg.backbone) == 20 * design.num_disks + 1


def test_inverse_statics_matches_the_core(client):
    d = preset("paper-2disk").with_overrides(friction_coefficient=0.0)
    req = InverseStatics.Request(use_design=True, design=design_msg(d), tip_angle=-math.pi / 4,
                                 total_tension=13.0)
    res = call(client, "inverse_statics", req)
    assert res.success and res.feasible, res.message
    ref = inverse_statics(d, -math.pi / 4, 13.0)
    assert res.tension_1 == pytest.approx(ref.t1, abs=NODE_VS_CORE_ABS)
    assert res.tension_2 == pytest.approx(ref.t2, abs=NODE_VS_CORE_ABS)
    assert res.configuration.tip_angle == pytest.approx(-math.pi / 4, abs=NODE_VS_CORE_ABS)
    # infeasible: answered, not raised
    res = call(client, "inverse_statics", InverseStatics.Request(
        use_design=True, design=design_msg(d), tip_angle=-math.pi / 4, total_tension=4.0))
    assert not res.success and not res.feasible and "t2" in res.message


def test_stability_service(client):
    res = call(client, "stability", Stability.Request(tension_1=12.0, tension_2=12.0))
    assert res.success, res.message
    assert res.stable is False  # straight, beyond T_BP
    assert res.critical_tension_found
    assert res.critical_tension_numeric == pytest.approx(22.04, rel=PAPER_DIGITS_REL)
    assert res.stability_margin == pytest.approx(22.043 - 24.0, abs=T_BP_DECIMALS_ABS_N)
    assert len(res.determinant) == 40
    d = preset("paper-1disk")
    res = call(client, "stability", Stability.Request(
        use_design=True, design=design_msg(d), tension_1=0.0, tension_2=0.0))
    assert res.success and res.stable
    # 1 N compressive (the 2-disk robot's critical tip force alone is 1.38 N)
    res = call(client, "stability", Stability.Request(tension_1=5.0, tension_2=5.0,
                                                      tip_force=_vec(0.0, -1.0)))
    ref = critical_tension(preset("paper-2disk"), axial_tip_force=1.0)
    assert res.critical_tension_numeric == pytest.approx(ref.numeric, abs=NODE_VS_CORE_ABS)
    assert res.critical_tension_numeric < 22.0
    res = call(client, "stability", Stability.Request(tension_1=5.0, tension_2=5.0,
                                                      tip_force=_vec(0.0, -2.0)))
    assert res.success and not res.critical_tension_found  # no positive T_BP
    assert res.critical_tension_numeric == 0.0 and math.isfinite(res.stability_margin)


def _vec(x, y):
    from geometry_msgs.msg import Vector3

    return Vector3(x=x, y=y, z=0.0)


def test_tip_stiffness_service(client):
    d = preset("paper-2disk").with_overrides(friction_coefficient=0.0)
    req = TipStiffness.Request(use_design=True, design=design_msg(d), by_command=True,
                               tip_angle=-math.pi / 4, total_tension=13.0)
    res = call(client, "tip_stiffness", req)
    assert res.success, res.message
    ref = tip_stiffness_at(d, theta_d=-math.pi / 4, total_tension=13.0)
    assert res.kyy == pytest.approx(ref.kyy, rel=NODE_VS_CORE_REL)
    np.testing.assert_allclose(res.compliance, ref.compliance.ravel(), rtol=NODE_VS_CORE_REL)
    req.mode = TipStiffness.Request.MODE_HELD_ANGLE
    held = call(client, "tip_stiffness", req)
    assert held.success and held.kyy > res.kyy


@pytest.mark.parametrize(("request_", "needle"), [
    (ForwardStatics.Request(tension_1=math.nan, tension_2=0.0), "tension_1"),
    (ForwardStatics.Request(tension_1=1.0, tension_2=-2.0), "tension_2"),
    (ForwardStatics.Request(use_design=True, design=RobotDesign(
        length_m=0.2, num_disks=0, hole_distance_m=0.01, youngs_modulus_pa=1e9,
        second_moment_m4=1e-12)), "num_disks"),
    (ForwardStatics.Request(use_design=True, design=RobotDesign(
        length_m=-0.2, num_disks=1, hole_distance_m=0.01, youngs_modulus_pa=1e9,
        second_moment_m4=1e-12)), "length_m"),
    (ForwardStatics.Request(tension_1=1.0, friction="sideways"), "friction"),
    (ForwardStatics.Request(tension_1=1.0, warm_start=[1.0, 2.0]), "warm_start"),
])
def test_bad_requests_answer_false_and_the_node_keeps_serving(client, model_process, request_,
                                                              needle):
    res = call(client, "forward_statics", request_)
    assert not res.success
    assert needle in res.message
    assert model_process.poll() is None
    good = call(client, "forward_statics", ForwardStatics.Request(tension_1=2.0))
    assert good.success


def test_bad_tip_stiffness_mode(client):
    res = call(client, "tip_stiffness", TipStiffness.Request(mode="floppy", tension_1=1.0))
    assert not res.success and "mode" in res.message


# ------------------------------------------------------------------ prediction stream
def test_measured_tensions_give_path_and_margin(client):
    node, ex, _ = client
    got = {"path": [], "margin": [], "diag": []}
    node.create_subscription(PathMsg, "/tdcr/predicted_shape", got["path"].append, 10)
    node.create_subscription(StabilityMargin, "/tdcr/stability_margin", got["margin"].append, 10)
    node.create_subscription(DiagnosticArray, "/diagnostics", got["diag"].append, 10)
    pub = node.create_publisher(JointState, "/tdcr/tendon_tensions", qos_profile_sensor_data)

    def send(t1, t2):
        msg = JointState(name=["tendon_1", "tendon_2"], effort=[t1, t2])
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        return msg.header.stamp

    deadline = time.monotonic() + TIMEOUT_S
    while not got["margin"] and time.monotonic() < deadline:  # discovery of the subscription
        send(12.0, 12.0)
        ex.spin_once(timeout_sec=0.05)
    assert got["margin"], "no stability_margin received"
    # a new measurement is answered within one period (50 ms) plus scheduling slack
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    got["margin"].clear()
    got["path"].clear()
    stamp = send(12.0, 12.0)
    t0 = time.monotonic()
    while not got["margin"] and time.monotonic() - t0 < 2.0:
        ex.spin_once(timeout_sec=0.005)
    latency = time.monotonic() - t0
    assert got["margin"], "the new measurement was not answered"
    m = got["margin"][-1]
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
    assert latency < MODEL_NODE_LATENCY_S
    assert m.converged and m.margin == pytest.approx(22.043 - 24.0, abs=T_BP_DECIMALS_ABS_N)
    assert m.stable is False  # straight beyond T_BP: the criterion, not just the margin
    t0 = time.monotonic()
    while not got["path"] and time.monotonic() - t0 < 2.0:
        ex.spin_once(timeout_sec=0.01)
    path = got["path"][-1]
    assert path.header.frame_id == "tdcr_base"
    xs = [p.pose.position.x for p in path.poses]
    assert max(abs(v) for v in xs) < NEWTON_ABS  # straight
    assert path.poses[-1].pose.position.y == pytest.approx(0.4, abs=NEWTON_ABS)
    # a bent, stable prediction
    send(8.0, 0.0)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        ex.spin_once(timeout_sec=0.01)
        if got["margin"] and got["margin"][-1].tension_1 == 8.0:
            break
    assert got["margin"][-1].stable is True and got["margin"][-1].margin > 0
    # invalid measurements are dropped, never published as NaN
    pub.publish(JointState(name=["tendon_1", "tendon_2"], effort=[math.nan, 1.0]))
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.5:
        ex.spin_once(timeout_sec=0.05)
    for m in got["margin"]:
        assert math.isfinite(m.margin) and math.isfinite(m.tension_1)
    assert got["diag"], "no /diagnostics"
    keys = {kv.key: kv.value for kv in got["diag"][-1].status[0].values}
    assert "solve rate (Hz)" in keys and "last residual (N)" in keys
    assert int(keys["rejected measurements"]) >= 1


# ------------------------------------------------------------------ packaging
def test_interface_definitions_are_installed_for_other_languages():
    share = Path(sys.prefix) / "share" / "tdcr_msgs_py"
    src = ROOT / "src" / "tdcr_msgs_py"
    for kind in ("msg", "srv"):
        files = sorted(p.name for p in (src / kind).glob(f"*.{kind}"))
        assert files
        for name in files:
            installed = share / kind / name
            assert installed.read_text() == (src / kind / name).read_text()
    cmake = (src / "CMakeLists.txt").read_text()
    for p in list((src / "msg").glob("*.msg")) + list((src / "srv").glob("*.srv")):
        assert f'"{p.parent.name}/{p.name}"' in cmake
    fwd = (share / "srv" / "ForwardStatics.srv").read_text()
    assert "---" in fwd and "bool success" in fwd and "string message" in fwd
