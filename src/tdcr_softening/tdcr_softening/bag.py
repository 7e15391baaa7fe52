"""rosbag2 folders (MCAP storage + metadata.yaml) written and read with the ``rosbags`` library.

No rclpy here: the recorder node hands over serialized CDR bytes, a receive time (ns) and a
topic's type and QoS; this module keeps the bag. Types come from the ``rosbags`` Jazzy
typestore; types it does not know (the project's ``tdcr_msgs_py`` and any other package) are
registered from their ``.msg`` text, found in the ``share/<package>/msg/`` folder of an
install prefix (``AMENT_PREFIX_PATH``, i.e. the ament index, then ``sys.prefix``), which both
build routes install. rosbags' type hashes (RIHS01) equal the ones rclpy advertises, so a bag
written here plays back in ``ros2 bag`` and opens in Foxglove.

Typical use::

    with BagWriter(default_bag_path()) as bag:
        bag.add_topic('/tdcr/tendon_tensions', 'sensor_msgs/msg/JointState', SENSOR_QOS)
        bag.write('/tdcr/tendon_tensions', receive_time_ns, raw_bytes)
    contents = read_bag(path)       # per-topic counts and deserialised messages
"""

from __future__ import annotations

import datetime as _dt
import logging
import os
import sys
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

LOG = logging.getLogger(__name__)

#: rosbag2 metadata version written (9: Jazzy's ``ros2 bag`` reads 1-9).
BAG_VERSION = 9
#: Prefix of the default bag folder name (``tdcr_YYYYmmdd-HHMMSS``).
DEFAULT_BAG_PREFIX = 'tdcr'


class RecordingError(RuntimeError):
    """A bag cannot be written or read as asked (unknown type, unknown topic, closed bag)."""


@dataclass(frozen=True)
class TopicQos:
    """The QoS a topic was recorded with (what ``ros2 bag`` stores as offered_qos_profiles).

    ``depth`` is the history depth (KEEP_LAST); reliable/best-effort and
    transient-local/volatile are the two choices that matter for matching publishers.
    """

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10

    def __post_init__(self):
        if int(self.depth) < 1:
            raise ValueError(f'depth must be >= 1, got {self.depth!r}')

    def to_rosbags(self) -> Qos:
        """The rosbags ``Qos`` record (infinite deadline/lifespan, automatic liveliness)."""
        infinite = QosTime(sec=0, nsec=0)  # rosbag2's encoding of "default/infinite"
        return Qos(
            history=QosHistory.KEEP_LAST,
            depth=int(self.depth),
            reliability=QosReliability.RELIABLE if self.reliable else QosReliability.BEST_EFFORT,
            durability=(QosDurability.TRANSIENT_LOCAL if self.transient_local
                        else QosDurability.VOLATILE),
            deadline=infinite,
            lifespan=infinite,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=infinite,
            avoid_ros_namespace_conventions=False,
        )

    @classmethod
    def from_rosbags(cls, qos: Qos) -> TopicQos:
        return cls(reliable=qos.reliability != QosReliability.BEST_EFFORT,
                   transient_local=qos.durability == QosDurability.TRANSIENT_LOCAL,
                   depth=max(1, int(qos.depth)))


#: Sensor streams (``tendon_tensions``): best effort, volatile, as rclpy's
#: ``qos_profile_sensor_data`` (depth 5); a recorder may use a deeper history.
SENSOR_QOS = TopicQos(reliable=False, transient_local=False, depth=5)
#: Commands, setpoints, predictions: reliable, volatile.
RELIABLE_QOS = TopicQos(reliable=True, transient_local=False, depth=10)
#: Latched data (the parameter snapshot): reliable, transient local.
LATCHED_QOS = TopicQos(reliable=True, transient_local=True, depth=1)


def default_bag_path(directory: str | os.PathLike = '.', now: _dt.datetime | None = None,
                     prefix: str = DEFAULT_BAG_PREFIX) -> Path:
    """``<directory>/<prefix>_YYYYmmdd-HHMMSS`` (local time), like ``ros2 bag record``'s
    ``rosbag2_YYYY_MM_DD-HH_MM_SS``; ``_2``, ``_3``, ... appended if that folder exists."""
    now = now or _dt.datetime.now()
    base = Path(directory) / f'{prefix}_{now:%Y%m%d-%H%M%S}'
    path, k = base, 1
    while path.exists():
        k += 1
        path = base.with_name(f'{base.name}_{k}')
    return path


# ---------------------------------------------------------------------------- types
def interface_prefixes(extra: Iterable[str | os.PathLike] = ()) -> list[Path]:
    """Install prefixes searched for ``share/<package>/msg/*.msg``: ``extra``, then
    ``AMENT_PREFIX_PATH`` (the ament index of a sourced workspace), then ``sys.prefix``."""
    candidates = [Path(p) for p in extra]
    candidates += [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
                   if p]
    candidates.append(Path(sys.prefix))
    seen, result = set(), []
    for p in candidates:
        key = os.path.realpath(p)
        if key not in seen:
            seen.add(key)
            result.append(p)
    return result


def find_msg_files(package: str, prefixes: Sequence[Path] | None = None) -> dict[str, Path]:
    """``{'<package>/msg/<Name>': path}`` of the first prefix whose share/ holds the package's
    ``msg/`` folder (an empty dict if none does)."""
    for prefix in prefixes if prefixes is not None else interface_prefixes():
        folder = Path(prefix) / 'share' / package / 'msg'
        files = sorted(folder.glob('*.msg')) if folder.is_dir() else []
        if files:
            return {f'{package}/msg/{f.stem}': f for f in files}
    return {}


class TypeRegistry:
    """The rosbags Jazzy typestore, extended on demand with the ``.msg`` types of installed
    packages (all of a package's messages at once, so nested project types resolve)."""

    def __init__(self, prefixes: Sequence[Path] | None = None):
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.prefixes = list(prefixes) if prefixes is not None else interface_prefixes()
        self._loaded_packages: set[str] = set()

    def knows(self, msgtype: str) -> bool:
        return msgtype in self.typestore.fielddefs

    def ensure(self, msgtype: str) -> None:
        """Make ``msgtype`` (``pkg/msg/Name``) known, registering its package's ``.msg`` files
        and, recursively, those of the packages they use. Raises RecordingError if not found."""
        if self.knows(msgtype):
            return
        package = _package_of(msgtype)
        self._register_package(package)
        if not self.knows(msgtype):
            raise RecordingError(
                f'message type {msgtype!r} is neither a ROS 2 Jazzy type nor found in '
                f'share/{package}/msg of {", ".join(str(p) for p in self.prefixes)}')

    def _register_package(self, package: str) -> None:
        if package in self._loaded_packages:
            return
        self._loaded_packages.add(package)
        files = find_msg_files(package, self.prefixes)
        types = {}
        for name, path in files.items():
            types.update(get_types_from_msg(path.read_text(encoding='utf-8'), name))
        # types used by these messages that the store lacks (another custom package)
        for fields in [t[1] for t in types.values()]:
            for used in _used_types(fields):
                if used not in types and not self.knows(used):
                    self._register_package(_package_of(used))
        if types:
            self.typestore.register(types)
            LOG.debug('registered %d types of %s', len(types), package)

    def msgdef_and_hash(self, msgtype: str) -> tuple[str, str]:
        """(concatenated ``.msg`` definition as rosbag2 stores it, RIHS01 type hash)."""
        self.ensure(msgtype)
        msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        return msgdef, self.typestore.hash_rihs01(msgtype)


def _package_of(msgtype: str) -> str:
    parts = msgtype.split('/')
    if len(parts) != 3 or not all(parts):
        raise RecordingError(f"message type must look like 'pkg/msg/Name', got {msgtype!r}")
    return parts[0]


def _used_types(fields) -> Iterator[str]:
    """Names of the message types referenced by rosbags field descriptions
    (``(Nodetype.NAME, 'pkg/msg/T')``, possibly inside an array or sequence)."""
    for _, desc in fields:
        kind, detail = desc
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            kind, detail = detail[0]
        if kind == Nodetype.NAME:
            yield detail


# ---------------------------------------------------------------------------- writing
class BagWriter:
    """A rosbag2 folder being written: MCAP storage (or ``storage='sqlite3'``),
    ``metadata.yaml`` written by ``close``.

    ``path`` must not exist yet. Messages are the serialized CDR bytes as received from DDS
    (``raw=True`` subscriptions) with their receive time in ns since the epoch. ``close`` must
    run for the bag to be complete (the MCAP summary and metadata.yaml are written there).
    """

    def __init__(self, path: str | os.PathLike, registry: TypeRegistry | None = None,
                 storage: str = 'mcap'):
        self.path = Path(path)
        self.registry = registry or TypeRegistry()
        plugins = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
        if storage not in plugins:
            raise ValueError(f"storage must be one of {', '.join(plugins)}, got {storage!r}")
        try:
            self._writer = Writer(self.path, version=BAG_VERSION,
                                  storage_plugin=plugins[storage])
        except WriterError as exc:
            raise RecordingError(f'cannot write bag {self.path}: {exc}') from None
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self._open = False

    # context manager: close on normal exit and on exceptions (a partial bag stays readable)
    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._open

    def open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer.open()
        self._open = True

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def add_topic(self, topic: str, msgtype: str, qos: TopicQos = RELIABLE_QOS) -> None:
        """Register a topic (once) with its type and the QoS it is recorded with."""
        if not self._open:
            raise RecordingError(f'bag {self.path} is not open')
        if topic in self._connections:
            raise RecordingError(f'topic {topic} was added already')
        msgdef, rihs01 = self.registry.msgdef_and_hash(msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=rihs01,
            offered_qos_profiles=[qos.to_rosbags()])
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized message of a registered topic."""
        if not self._open:
            raise RecordingError(f'bag {self.path} is not open')
        try:
            connection = self._connections[topic]
        except KeyError:
            raise RecordingError(f'topic {topic} was not added to the bag') from None
        self._writer.write(connection, int(timestamp_ns), data)
        self.counts[topic] += 1

    def set_custom_data(self, key: str, value: str) -> None:
        """A string stored in metadata.yaml's ``custom_data``."""
        self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml (idempotent)."""
        if self._open:
            self._open = False
            self._writer.close()


# ---------------------------------------------------------------------------- reading
@dataclass
class BagContents:
    """What :func:`read_bag` found: per-topic counts, types, QoS and (optionally) messages as
    ``(receive time ns, message)`` in time order."""

    path: Path
    counts: dict[str, int]
    types: dict[str, str]
    qos: dict[str, TopicQos]
    start_ns: int
    end_ns: int
    type_hashes: dict[str, str] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, object]]] = field(default_factory=dict)
    metadata_counts: dict[str, int] = field(default_factory=dict)


def read_bag(path: str | os.PathLike, deserialize: bool = True,
             topics: Iterable[str] | None = None) -> BagContents:
    """Open a rosbag2 folder and count (and deserialise) its messages per topic.

    Types are taken from the definitions stored in the bag itself, so a bag is readable
    without the packages that wrote it. ``counts`` are counted from the storage;
    ``metadata_counts`` are those metadata.yaml claims (they must agree for a cleanly closed
    bag). Raises RecordingError if the folder is not a readable bag.
    """
    path = Path(path)
    wanted = set(topics) if topics is not None else None
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            contents = BagContents(
                path=path, counts={c.topic: 0 for c in conns},
                types={c.topic: c.msgtype for c in conns},
                qos={c.topic: TopicQos.from_rosbags(c.ext.offered_qos_profiles[0])
                     for c in conns if c.ext.offered_qos_profiles},
                start_ns=reader.start_time, end_ns=reader.end_time,
                type_hashes={c.topic: c.digest for c in conns},
                metadata_counts={c.topic: c.msgcount for c in conns})
            if deserialize:
                contents.messages = {c.topic: [] for c in conns}
            for conn, timestamp, raw in reader.messages(connections=conns):
                contents.counts[conn.topic] += 1
                if deserialize:
                    contents.messages[conn.topic].append(
                        (timestamp, reader.deserialize(raw, conn.msgtype)))
    except Exception as exc:
        _reraise_reading(path, exc)
    return contents


def _reraise_reading(path: Path, exc: Exception):
    """A RecordingError for I/O problems and rosbags' own errors; anything else as it is."""
    if isinstance(exc, (OSError, ValueError)) or type(exc).__module__.startswith('rosbags'):
        raise RecordingError(f'cannot read bag {path}: {exc}') from exc
    raise exc


@dataclass(frozen=True)
class RawTopic:
    """A recorded topic as replay needs it."""

    name: str
    msgtype: str
    qos: TopicQos
    count: int


def bag_topics(path: str | os.PathLike) -> list[RawTopic]:
    """The topics of a bag (from its metadata), sorted by name."""
    try:
        reader = Reader(Path(path))
        reader.open()
    except Exception as exc:
        _reraise_reading(Path(path), exc)
    try:
        return sorted((RawTopic(c.topic, c.msgtype,
                                TopicQos.from_rosbags(c.ext.offered_qos_profiles[0])
                                if c.ext.offered_qos_profiles else RELIABLE_QOS,
                                c.msgcount) for c in reader.connections),
                      key=lambda t: t.name)
    finally:
        reader.close()


def iter_raw(path: str | os.PathLike,
             topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
    """``(topic, receive time ns, serialized bytes)`` in time order (for replay)."""
    wanted = set(topics) if topics is not None else None
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        for conn, timestamp, raw in reader.messages(connections=conns):
            yield conn.topic, timestamp, bytes(raw)


# ------------------------------------------------------------------ checking a recording
@dataclass(frozen=True)
class StampedComparison:
    """A bag's messages against an independent subscriber's, by unique key (e.g. header
    stamps), over the span both received (``lo`` .. ``hi``)."""

    in_bag: list
    in_subscriber: list
    missing_in_bag: list
    missing_in_subscriber: list


def compare_stamped(bag_keys: Sequence, subscriber_keys: Sequence) -> StampedComparison:
    """Compare two sorted key lists where both listened: the recorder and a subscriber are
    matched with a publisher at different moments of discovery (seconds apart on a loaded
    machine) and stop at different moments, so only the common span says anything."""
    if not bag_keys or not subscriber_keys:
        return StampedComparison([], [], list(subscriber_keys), list(bag_keys))
    lo = max(bag_keys[0], subscriber_keys[0])
    hi = min(bag_keys[-1], subscriber_keys[-1])
    in_bag = [k for k in bag_keys if lo <= k <= hi]
    in_sub = [k for k in subscriber_keys if lo <= k <= hi]
    return StampedComparison(in_bag, in_sub, sorted(set(in_sub) - set(in_bag)),
                             sorted(set(in_bag) - set(in_sub)))


@dataclass(frozen=True)
class RunComparison:
    """A bag's run of messages against a subscriber's (:func:`compare_runs`): ``contiguous``
    when ``bag_run`` stands as one unbroken run in the subscriber's messages."""

    bag_run: list
    subscriber_window: list
    contiguous: bool


def compare_runs(bag: Sequence[tuple[int, object]], subscriber: Sequence[tuple[int, object]],
                 margin_ns: int = 500_000_000) -> RunComparison:
    """Compare messages without unique keys (e.g. reliable motor commands) by receive time
    (ns, one clock for both, e.g. the system clock of one host) over the common span less
    ``margin_ns`` at each end: nothing lost or added means the bag's run appears unbroken in
    the subscriber's sequence."""
    if not bag or not subscriber:
        return RunComparison([], [], False)
    lo = max(bag[0][0], subscriber[0][0]) + margin_ns
    hi = min(bag[-1][0], subscriber[-1][0]) - margin_ns
    run = [v for t, v in bag if lo <= t <= hi]
    window = [v for t, v in subscriber if lo <= t <= hi]
    values = [v for _, v in subscriber]
    n = len(run)
    found = n > 0 and any(values[i] == run[0] and values[i:i + n] == run
                          for i in range(len(values) - n + 1))
    return RunComparison(run, window, found)
