"""The recorder: every topic of the tdcr graph into a rosbag2 folder (MCAP + metadata.yaml).

``tdcr_record [-o BAG]`` (or ``ros2 run tdcr_softening tdcr_record``; node ``/tdcr/recorder``).

* Polls the graph every ``discovery_period_s`` and subscribes, raw (serialized bytes, no
  deserialisation), to every topic at or below ``namespaces`` (default ``/tdcr``) plus
  ``extra_topics`` (default ``/diagnostics``), minus ``exclude_topics``. Topics appearing later
  are picked up by the next poll.
* QoS per topic: best effort (sensor data) for ``sensor_topics`` (default
  ``/tdcr/tendon_tensions``) and for topics whose publishers all offer best effort; reliable
  otherwise, with a deep history (``history_depth``) so a busy recorder loses nothing;
  transient local when every publisher offers it (latched data published before the recorder
  started is recorded too).
* Each message is written with its receive time (the middleware's ``received_timestamp``, ns
  since the epoch), as ``ros2 bag record`` does.
* The design and every node's parameters go into the bag: the recorder lists the nodes, asks
  each for ``list_parameters`` / ``get_parameters`` (``call_async``, nothing blocks a
  callback), keeps them up to date from ``/parameter_events``, and publishes the snapshot as
  JSON (std_msgs/String, reliable + transient local) on ``parameters`` (``/tdcr/parameters``),
  writing each snapshot into the bag as well; the last one is also stored in metadata.yaml's
  ``custom_data`` (key ``tdcr_parameters``).
* Ctrl-C or SIGTERM closes the bag cleanly (MCAP summary, metadata.yaml): it stays readable.

The bag itself is kept by :mod:`tdcr_softening.recording` (no rclpy there).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterEvent,
)
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy._rclpy_pybind11 import RCLError
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from tdcr_model.nodes.runner import spin
from tdcr_model.ros_convert import message_class
from tdcr_model.ros_params import DESIGN_PREFIX

from ..bag import BagWriter, RecordingError, TopicQos, default_bag_path

PARAMETER_EVENTS = '/parameter_events'


def _jsonable(value):
    """A parameter value for JSON (arrays as lists, non-finite floats as strings)."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return [_jsonable(v) for v in (value.tolist() if hasattr(value, 'tolist') else value)]
    if isinstance(value, bytes):
        return list(value)
    return value


def to_rclpy_qos(qos: TopicQos) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local
                    else DurabilityPolicy.VOLATILE))


class RecorderNode(Node):
    """Records the tdcr graph into a rosbag2 folder; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('recorder', namespace=kwargs.pop('namespace', 'tdcr'), **kwargs)
        self._declare_parameters()
        p = self.get_parameter
        output = p('output').value
        self.bag_path = default_bag_path() if not output else output
        self.namespaces = [n.rstrip('/') or '/' for n in p('namespaces').value]
        self.extra_topics = {t for t in p('extra_topics').value if t}
        self.exclude_topics = {t for t in p('exclude_topics').value if t}
        self.sensor_topics = {self._absolute(t) for t in p('sensor_topics').value}
        self.history_depth = p('history_depth').value
        self.sensor_depth = p('sensor_history_depth').value
        self.parameter_timeout_s = p('parameter_timeout_s').value

        # One writer, touched under a lock (a MultiThreadedExecutor in a composed graph may run
        # the recorder's callbacks and future callbacks on different threads).
        self._lock = threading.Lock()
        self.bag = BagWriter(self.bag_path)  # checks the folder; created by open() below
        self._recorded: dict[str, object] = {}
        self._skipped: dict[str, str] = {}
        self._group = MutuallyExclusiveCallbackGroup()

        # the parameter snapshot: /<ns>/<node> -> {"status": ..., "parameters": {...}}
        self._nodes: dict[str, dict] = {}
        self._first_seen: dict[str, float] = {}
        self._parameter_clients: dict[str, tuple] = {}
        self.parameters_topic = self._absolute(p('parameters_topic').value)
        self._pub_params = self.create_publisher(
            String, self.parameters_topic, QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.exclude_topics.add(self.parameters_topic)
        self.create_subscription(ParameterEvent, PARAMETER_EVENTS, self._on_parameter_event,
                                 QoSProfile(depth=1000), callback_group=self._group)
        self._snapshot_dirty = True
        self.create_timer(p('discovery_period_s').value, self._discover,
                          callback_group=self._group)

        # the bag last, and closed again if the start fails (e.g. SIGTERM during start-up
        # invalidates the context): a folder left behind is always a readable bag
        self.bag.open()
        try:
            self.bag.add_topic(self.parameters_topic, 'std_msgs/msg/String',
                               TopicQos(reliable=True, transient_local=True, depth=1))
            self._discover()
        except BaseException:
            self.close()
            raise
        self.get_logger().info(f'recording to {self.bag_path} (topics below '
                               f'{", ".join(self.namespaces)} and {sorted(self.extra_topics)})')

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        def desc(text, read_only=True, **kw):
            return ParameterDescriptor(description=text, read_only=read_only, **kw)

        self.declare_parameter('output', '', desc(
            'bag folder to create (must not exist); empty: ./tdcr_YYYYmmdd-HHMMSS'))
        self.declare_parameter('namespaces', ['/tdcr'], desc(
            'record every topic at or below these namespaces'))
        self.declare_parameter('extra_topics', ['/diagnostics'], desc(
            'further topics to record (absolute names)'))
        self.declare_parameter('exclude_topics', [''], desc(
            'topics never recorded (absolute names)'))
        self.declare_parameter('sensor_topics', ['tendon_tensions'], desc(
            'topics subscribed with sensor-data QoS (best effort); relative to the namespace'))
        self.declare_parameter('history_depth', 1000, desc(
            'history depth of the reliable subscriptions (messages)',
            integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter('sensor_history_depth', 100, desc(
            'history depth of the best-effort subscriptions (messages)',
            integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter('discovery_period_s', 0.5, desc(
            'period of the graph polling for new topics and nodes (s)',
            floating_point_range=[FloatingPointRange(from_value=0.05, to_value=60.0)]))
        self.declare_parameter('parameter_timeout_s', 10.0, desc(
            "how long to wait for a node's parameter services before noting them missing (s)",
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=600.0)]))
        self.declare_parameter('parameters_topic', 'parameters', desc(
            'topic of the JSON parameter snapshot (std_msgs/String, transient local)'))

    def _absolute(self, name: str) -> str:
        if name.startswith('/'):
            return name
        ns = self.get_namespace().rstrip('/')
        return f'{ns}/{name}'

    # ------------------------------------------------------------------ discovery
    def _wanted(self, topic: str) -> bool:
        if topic in self.exclude_topics:
            return False
        if topic in self.extra_topics:
            return True
        return any(ns == '/' or topic == ns or topic.startswith(ns + '/')
                   for ns in self.namespaces)

    def _discover(self) -> None:
        if not self.bag.is_open:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._skipped or not self._wanted(topic):
                continue
            self._subscribe(topic, types)
        self._discover_nodes()
        if self._snapshot_dirty:
            self._publish_snapshot()

    def _topic_qos(self, topic: str) -> TopicQos:
        offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
        if topic in self.sensor_topics:
            return TopicQos(reliable=False, transient_local=False, depth=self.sensor_depth)
        # a reliable subscription does not match a best-effort publisher; a transient-local
        # one does not match a volatile publisher
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        latched = bool(offered) and all(
            q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        return TopicQos(reliable=reliable, transient_local=latched,
                        depth=self.history_depth if reliable else self.sensor_depth)

    def _subscribe(self, topic: str, types: list[str]) -> None:
        if len(types) != 1:
            self._skip(topic, f'{len(types)} types on one topic: {", ".join(types)}')
            return
        msgtype = types[0]
        if not self.get_publishers_info_by_topic(topic):
            return  # only subscribers so far: the QoS to match is not known yet
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            self._skip(topic, f'type {msgtype} not importable: {exc}')
            return
        qos = self._topic_qos(topic)
        try:
            with self._lock:
                self.bag.add_topic(topic, msgtype, qos)
        except RecordingError as exc:
            self._skip(topic, str(exc))
            return

        def on_message(data: bytes, info: dict, topic=topic) -> None:
            stamp = info.get('received_timestamp') or self.get_clock().now().nanoseconds
            with self._lock:
                if self.bag.is_open:
                    self.bag.write(topic, stamp, data)

        self._recorded[topic] = self.create_subscription(
            cls, topic, on_message, to_rclpy_qos(qos), raw=True, callback_group=self._group)
        self.get_logger().info(
            f'recording {topic} [{msgtype}] ({"reliable" if qos.reliable else "best effort"}'
            f'{", transient local" if qos.transient_local else ""})')

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped[topic] = reason
        self.get_logger().warn(f'not recording {topic}: {reason}')

    # ------------------------------------------------------------------ node parameters
    def _discover_nodes(self) -> None:
        me = self.get_fully_qualified_name()
        now = time.monotonic()
        for name, ns in self.get_node_names_and_namespaces():
            fqn = f'{ns.rstrip("/")}/{name}'
            if fqn == me or name.startswith('_'):
                continue
            entry = self._nodes.get(fqn)
            if entry is None:
                self._nodes[fqn] = entry = {'status': 'pending', 'parameters': {}}
                self._first_seen[fqn] = now
                self._parameter_clients[fqn] = (
                    self.create_client(ListParameters, f'{fqn}/list_parameters',
                                       callback_group=self._group),
                    self.create_client(GetParameters, f'{fqn}/get_parameters',
                                       callback_group=self._group))
            if entry['status'] == 'pending':
                self._request_parameters(fqn, now)

    def _request_parameters(self, fqn: str, now: float) -> None:
        list_client, _ = self._parameter_clients[fqn]
        if list_client.service_is_ready():
            self._nodes[fqn]['status'] = 'requested'
            future = list_client.call_async(ListParameters.Request(depth=0))
            future.add_done_callback(lambda f, fqn=fqn: self._on_list(fqn, f))
        elif now - self._first_seen[fqn] > self.parameter_timeout_s:
            self._nodes[fqn]['status'] = 'no parameter services'
            self._snapshot_dirty = True

    def _on_list(self, fqn: str, future) -> None:
        result = future.result()
        if result is None:
            self._nodes[fqn]['status'] = 'list_parameters failed'
            self._snapshot_dirty = True
            return
        names = list(result.result.names)
        _, get_client = self._parameter_clients[fqn]
        f = get_client.call_async(GetParameters.Request(names=names))
        f.add_done_callback(lambda f, fqn=fqn, names=names: self._on_get(fqn, names, f))

    def _on_get(self, fqn: str, names: list[str], future) -> None:
        result = future.result()
        entry = self._nodes[fqn]
        if result is None:
            entry['status'] = 'get_parameters failed'
        else:
            for name, value in zip(names, result.values, strict=False):
                entry['parameters'][name] = _jsonable(parameter_value_to_python(value))
            entry['status'] = 'ok'
        self._snapshot_dirty = True
        self._publish_snapshot()

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        entry = self._nodes.get(event.node)
        if entry is None or entry['status'] != 'ok':
            return  # not yet listed: the service answer will hold the current values
        for p in (*event.new_parameters, *event.changed_parameters):
            entry['parameters'][p.name] = _jsonable(parameter_value_to_python(p.value))
        for p in event.deleted_parameters:
            entry['parameters'].pop(p.name, None)
        self._snapshot_dirty = True
        self._publish_snapshot()

    def snapshot(self) -> dict:
        """The parameter snapshot: the design (from the first node with ``design.*``
        parameters, e.g. /tdcr/model) and every node's parameters."""
        design = None
        for fqn in sorted(self._nodes):
            params = self._nodes[fqn]['parameters']
            values = {k[len(DESIGN_PREFIX):]: v for k, v in params.items()
                      if k.startswith(DESIGN_PREFIX)}
            if values:
                design = {'source': fqn, **values}
                break
        return {'recorder': self.get_fully_qualified_name(),
                'stamp_ns': self.get_clock().now().nanoseconds,
                'design': design,
                'nodes': {k: self._nodes[k] for k in sorted(self._nodes)}}

    def _publish_snapshot(self) -> None:
        self._snapshot_dirty = False
        text = json.dumps(self.snapshot(), sort_keys=True)
        msg = String(data=text)
        self._pub_params.publish(msg)
        stamp = self.get_clock().now().nanoseconds
        raw = serialize_message(msg)
        with self._lock:
            if self.bag.is_open:
                self.bag.write(self.parameters_topic, stamp, raw)
                self.bag.set_custom_data('tdcr_parameters', text)

    # ------------------------------------------------------------------ shutdown
    def close(self) -> dict[str, int]:
        """Close the bag (idempotent); returns the per-topic message counts."""
        with self._lock:
            if self.bag.is_open:
                self.bag.set_custom_data('tdcr_recorder', json.dumps(
                    {'namespaces': self.namespaces, 'extra_topics': sorted(self.extra_topics),
                     'skipped': self._skipped}, sort_keys=True))
                self.bag.close()
            return dict(self.bag.counts)


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='tdcr_record', description='Record every tdcr topic into a rosbag2 folder (MCAP).')
    parser.add_argument('-o', '--output', default=None,
                        help='bag folder to create (default: ./tdcr_YYYYmmdd-HHMMSS; '
                             'same as the parameter "output")')
    return parser.parse_args(argv)


def main(args=None) -> None:
    argv = sys.argv if args is None else args
    options = parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    overrides = [Parameter('output', value=options.output)] if options.output else []
    try:
        node = RecorderNode(parameter_overrides=overrides)
    except (RecordingError, OSError) as exc:
        print(f'tdcr_record: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        raise SystemExit(1) from None
    except (KeyboardInterrupt, ExternalShutdownException, RCLError):
        if rclpy.ok():
            raise
        print('tdcr_record: stopped during start-up', file=sys.stderr)  # bag closed by then
        return

    def close() -> None:
        counts = node.close()
        print(f'tdcr_record: bag {node.bag_path} closed: {sum(counts.values())} messages on '
              f'{len(counts)} topics', flush=True)

    spin(node, on_stop=close)


if __name__ == '__main__':  # pragma: no cover
    main()
