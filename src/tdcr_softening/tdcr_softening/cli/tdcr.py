"""``tdcr``: a small command-line tool for the running graph (there is no ``ros2`` CLI here).

    tdcr echo TOPIC [--count N] [--timeout S]         print messages (YAML-like)
    tdcr call SERVICE [JSON] [--timeout S]            call a service with fields from JSON
    tdcr command --theta RAD (--stiffness N_PER_M [--direction y|x|RAD] | --total-tension N)
    tdcr status [--seconds S]                         nodes, topic rates, diagnostics

Names are resolved in the ``/tdcr`` namespace unless they start with ``/``; the types of
topics and services are taken from the graph. Exit code 0 on success, 1 when the graph did not
answer in time, 2 for bad arguments (one line naming the argument).
"""

from __future__ import annotations

import argparse
import array
import json
import math
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from tdcr_model.cli_support import ArgumentParser, UsageError
from tdcr_model.graph import NAMESPACE as GRAPH_NAMESPACE
from tdcr_model.ros_convert import message_class

NAMESPACE = f"/{GRAPH_NAMESPACE}"


def resolve(name: str) -> str:
    return name if name.startswith("/") else f"{NAMESPACE}/{name}"


def to_plain(msg):
    """A message as plain Python (dicts, lists, numbers, strings)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array)) or type(msg).__name__ == "ndarray":
        return [to_plain(v) for v in msg]
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if hasattr(msg, "item"):
        return msg.item()
    return msg


def fill(msg, values: dict):
    """Set the fields of ``msg`` from a dict (nested dicts for nested messages)."""
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        if key not in fields:
            raise UsageError(f"argument JSON: {type(msg).__name__} has no field {key!r}; "
                             f"fields: {', '.join(fields)}")
        current = getattr(msg, key)
        if isinstance(value, dict) and hasattr(current, "get_fields_and_field_types"):
            fill(current, value)
        else:
            if isinstance(current, float) and isinstance(value, int):
                value = float(value)
            try:
                setattr(msg, key, value)
            except (AssertionError, TypeError, ValueError) as exc:
                raise UsageError(f"argument JSON: field {key!r}: {exc}") from None
    return msg


def _yaml(value, indent=0) -> str:
    pad = "  " * indent
    if isinstance(value, dict):
        lines = []
        for k, v in value.items():
            if isinstance(v, (dict, list)) and v:
                lines.append(f"{pad}{k}:")
                lines.append(_yaml(v, indent + 1))
            else:
                lines.append(f"{pad}{k}: {v}")
        return "\n".join(lines)
    if isinstance(value, list):
        if all(not isinstance(v, (dict, list)) for v in value):
            return f"{pad}{value}"
        return "\n".join(f"{pad}-\n{_yaml(v, indent + 1)}" for v in value)
    return f"{pad}{value}"


def _wait_for(node: Node, predicate, timeout: float):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        out = predicate()
        if out:
            return out
        rclpy.spin_once(node, timeout_sec=0.05)
    return None


def _type_of(listing, name: str, node: Node, timeout: float) -> str | None:
    """The type of a topic or service ``name`` in ``listing()`` (the graph's names and types),
    waiting up to ``timeout`` s for it to appear."""

    def find():
        return next((types[0] for n, types in listing() if n == name and types), None)

    return _wait_for(node, find, timeout)


def _topic_type(node: Node, topic: str, timeout: float) -> str | None:
    return _type_of(node.get_topic_names_and_types, topic, node, timeout)


def _qos_for(node: Node, topic: str) -> QoSProfile:
    infos = node.get_publishers_info_by_topic(topic)
    if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
        return qos_profile_sensor_data
    return QoSProfile(depth=50)


def cmd_echo(node: Node, args) -> int:
    topic = resolve(args.topic)
    type_name = _topic_type(node, topic, args.timeout)
    if type_name is None:
        print(f"tdcr echo: no publisher of {topic} within {args.timeout:g} s", file=sys.stderr)
        return 1
    cls = message_class(type_name)
    got = []
    node.create_subscription(cls, topic, got.append, _qos_for(node, topic))
    printed = 0
    t0 = time.monotonic()
    while printed < args.count and time.monotonic() - t0 < args.timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
        while got and printed < args.count:
            msg = got.pop(0)
            print(json.dumps(to_plain(msg)) if args.json else _yaml(to_plain(msg)))
            if not args.json:
                print("---")
            printed += 1
    return 0 if printed else 1


def _service_type(node: Node, service: str, timeout: float) -> str | None:
    return _type_of(node.get_service_names_and_types, service, node, timeout)


def call_service(node: Node, service: str, fields: dict, timeout: float):
    type_name = _service_type(node, service, timeout)
    if type_name is None:
        return None, f"no service {service} within {timeout:g} s"
    cls = message_class(type_name)
    client = node.create_client(cls, service)
    if not client.wait_for_service(timeout_sec=timeout):
        return None, f"service {service} not ready"
    fut = client.call_async(fill(cls.Request(), fields))
    t0 = time.monotonic()
    while not fut.done() and time.monotonic() - t0 < timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
    if not fut.done():
        return None, f"service {service} did not answer within {timeout:g} s"
    return fut.result(), ""


def cmd_call(node: Node, args) -> int:
    try:
        fields = json.loads(args.request) if args.request else {}
    except json.JSONDecodeError as exc:
        raise UsageError(f"argument JSON: {exc}") from None
    if not isinstance(fields, dict):
        raise UsageError("argument JSON: must be an object of field: value")
    res, err = call_service(node, resolve(args.service), fields, args.timeout)
    if res is None:
        print(f"tdcr call: {err}", file=sys.stderr)
        return 1
    print(json.dumps(to_plain(res)) if args.json else _yaml(to_plain(res)))
    return 0


def cmd_command(node: Node, args) -> int:
    if (args.stiffness is None) == (args.total_tension is None):
        raise UsageError("give either --stiffness or --total-tension")
    direction = {"x": 0.0, "y": math.pi / 2}.get(args.direction)
    if direction is None:
        try:
            direction = float(args.direction)
        except ValueError:
            raise UsageError(f"argument --direction: x, y or an angle in rad, got "
                             f"{args.direction!r}") from None
    cmd = {"tip_angle": args.theta, "stiffness_direction": direction}
    if args.stiffness is not None:
        cmd.update(mode=0, stiffness=args.stiffness)
    else:
        cmd.update(mode=1, total_tension=args.total_tension)
    res, err = call_service(node, resolve("softening/set_command"), {"command": cmd},
                            args.timeout)
    if res is None:
        print(f"tdcr command: {err}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(to_plain(res)))
    elif res.success:
        print(f"accepted: T1 = {res.tension_1:.3f} N, T2 = {res.tension_2:.3f} N, predicted "
              f"stiffness {res.predicted_stiffness:.3f} N/m")
    else:
        print(f"rejected: {res.message}")
    return 0 if res.success else 1


#: ``tdcr status`` waits until the discovered topic list is unchanged for STABLE_S seconds,
#: at most DISCOVERY_S.
STABLE_S = 1.0
DISCOVERY_S = 5.0


def _rate_hz(times: list[float]) -> float:
    """Message rate from receive times: (n - 1) over the first-to-last span (0 below 2)."""
    if len(times) < 2 or times[-1] <= times[0]:
        return 0.0
    return (len(times) - 1) / (times[-1] - times[0])


def cmd_status(node: Node, args) -> int:
    from diagnostic_msgs.msg import DiagnosticArray

    diags: dict[str, object] = {}
    stamps: dict[str, list[float]] = {}

    def graph_topics():
        return sorted((n, t[0]) for n, t in node.get_topic_names_and_types()
                      if n.startswith(NAMESPACE + "/") and t)

    def graph():
        nodes = sorted(node.get_node_names_and_namespaces())
        return graph_topics(), nodes

    def subscribe(topics):
        for name, type_name in topics:
            if name in stamps:
                continue
            try:
                cls = message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                continue
            stamps[name] = []

            def bump(_msg, key=name):
                stamps[key].append(time.monotonic())

            node.create_subscription(cls, name, bump, _qos_for(node, name))

    # discovery: until the topic and node lists have not changed for STABLE_S (at most
    # DISCOVERY_S); topics discovered later still join during the measurement
    t_start = time.monotonic()
    seen, since = graph(), time.monotonic()
    while time.monotonic() - t_start < DISCOVERY_S and (
            not seen[0] or time.monotonic() - since < STABLE_S):
        rclpy.spin_once(node, timeout_sec=0.05)
        now_seen = graph()
        if now_seen != seen:
            seen, since = now_seen, time.monotonic()
    subscribe(seen[0])
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda m: diags.update({s.name: s for s in m.status}), 50)
    t0 = next_check = time.monotonic()
    while time.monotonic() - t0 < args.seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() >= next_check:
            subscribe(graph_topics())
            next_check = time.monotonic() + 0.25
    nodes = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()
                   if n != node.get_name())
    print("nodes:")
    for n in nodes:
        print(f"  {n}")
    print(f"topics (rate over {args.seconds:g} s: messages between the first and the last "
          f"received):")
    for name in sorted(stamps):
        print(f"  {name:40s} {_rate_hz(stamps[name]):8.1f} Hz  ({len(stamps[name])} messages)")
    print("diagnostics:")
    levels = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
    for name, st in sorted(diags.items()):
        level = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
        print(f"  [{levels.get(level, level)}] {name}: {st.message}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="tdcr", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    e = sub.add_parser("echo", help="print messages of a topic")
    e.add_argument("topic")
    e.add_argument("--count", type=int, default=1)
    e.add_argument("--timeout", type=float, default=10.0)
    e.add_argument("--json", action="store_true")
    c = sub.add_parser("call", help="call a service")
    c.add_argument("service")
    c.add_argument("request", nargs="?", default="", help="JSON object of request fields")
    c.add_argument("--timeout", type=float, default=10.0)
    c.add_argument("--json", action="store_true")
    m = sub.add_parser("command", help="send a softening command")
    m.add_argument("--theta", type=float, required=True, help="tip angle theta_d (rad)")
    m.add_argument("--stiffness", type=float, help="desired tip stiffness (N/m)")
    m.add_argument("--direction", default="y", help="x, y or an angle (rad) (default y)")
    m.add_argument("--total-tension", type=float, help="total tension T_d (N)")
    m.add_argument("--timeout", type=float, default=30.0)
    m.add_argument("--json", action="store_true")
    s = sub.add_parser("status", help="nodes, topic rates and diagnostics")
    s.add_argument("--seconds", type=float, default=2.0)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(f"tdcr: error: {exc}", file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node("tdcr_cli", start_parameter_services=False)
    try:
        handler = {"echo": cmd_echo, "call": cmd_call, "command": cmd_command,
                   "status": cmd_status}[args.command]
        return handler(node, args)
    except UsageError as exc:
        print(f"tdcr: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
