"""The recorder (tdcr_record) and replay (tdcr_replay) against a publisher process.

One recording is made per module: recording_publisher.py (100 Hz JointState, sensor QoS;
20 Hz Float64MultiArray and 10 Hz tdcr_msgs_py/SofteningState, reliable) in one process, the
recorder in another, SIGTERMed after RECORD_S. An independent subscriber in this process,
with the recorder's QoS, numbers what it got; the bag must hold exactly the messages it got
within the bag's [first, last] sequence window (every message, every topic: on localhost the
best-effort stream loses nothing either, so the sensor topic is held to the same rule). The
bag is read with rosbags and, independently, with mcap + mcap-ros2-support; then replayed.
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter as Tally

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from support.processes import BIN, start, stop
from support.recording import (
    LATCHED_QOS,
    PUBLISHER_SCRIPT,
    RELIABLE_QOS,
    SENSOR_QOS,
    Counter,
    sequence_number,
)
from support.tolerances import PERIOD_REL, RECORDED_FRACTION_MIN, REPLAY_SPAN_ABS_S, REPLAY_SPAN_REL

from tdcr_msgs_py.msg import SofteningState
from tdcr_softening.bag import (
    BagWriter,
    RecordingError,
    TopicQos,
    TypeRegistry,
    bag_topics,
    default_bag_path,
    read_bag,
)

RECORD_S = 5.0
TOPICS = {'/tdcr/tendon_tensions': (JointState, SENSOR_QOS),
          '/tdcr/motor_commands': (Float64MultiArray, RELIABLE_QOS),
          '/tdcr/softening/state': (SofteningState, RELIABLE_QOS)}
TYPES = {'/tdcr/tendon_tensions': 'sensor_msgs/msg/JointState',
         '/tdcr/motor_commands': 'std_msgs/msg/Float64MultiArray',
         '/tdcr/softening/state': 'tdcr_msgs_py/msg/SofteningState',
         '/tdcr/parameters': 'std_msgs/msg/String'}
TIMEOUT_S = 20.0


@pytest.fixture(scope='module')
def recording(ros_context, tmp_path_factory):
    """Record RECORD_S of the publisher; yields the bag path, the independent counts, the
    recorder's output and the type hashes the graph advertised."""
    bag = tmp_path_factory.mktemp('bags') / 'run'
    counter = Counter(ros_context, 'independent_counter', TOPICS)
    publisher = start(str(BIN / 'python'), PUBLISHER_SCRIPT, '--change-after-s', '2.0')
    recorder = None
    try:
        assert counter.wait_for(lambda: all(counter.count(t) > 0 for t in TOPICS), TIMEOUT_S), \
            'the publisher process did not come up'
        recorder = start('tdcr_record', '-o', bag)

        def recorder_subscribed():
            return all(any(i.node_name == 'recorder'
                           for i in counter.node.get_subscriptions_info_by_topic(t))
                       for t in TOPICS)

        assert counter.wait_for(recorder_subscribed, TIMEOUT_S), stop(recorder)
        time.sleep(RECORD_S)
        assert recorder.poll() is None, stop(recorder)
        hashes = {}
        for topic in TOPICS:
            info = counter.node.get_publishers_info_by_topic(topic)
            h = info[0].topic_type_hash
            hashes[topic] = f'RIHS0{h.version}_{bytes(h.value).hex()}'
        recorder_out = stop(recorder)  # SIGTERM
        assert recorder.returncode == 0, recorder_out
        time.sleep(0.5)  # messages the recorder may still have got in flight reach us too
    finally:
        if recorder is not None and recorder.poll() is None:
            stop(recorder)
        stop(publisher)
    received = {t: [sequence_number(t, m) for m in counter.messages(t)] for t in TOPICS}
    counter.close()
    yield {'bag': bag, 'received': received, 'output': recorder_out, 'hashes': hashes}


def _bag_sequences(contents):
    return {t: [sequence_number(t, m) for _, m in contents.messages[t]] for t in TOPICS}


# ------------------------------------------------------------------ the recording
def test_bag_holds_every_message_the_independent_subscriber_got(recording):
    contents = read_bag(recording['bag'])
    assert set(contents.types) == set(TYPES)
    assert contents.types == TYPES
    assert contents.counts == contents.metadata_counts  # metadata.yaml written at close
    seqs = _bag_sequences(contents)
    for topic in TOPICS:
        in_bag = seqs[topic]
        assert in_bag == sorted(in_bag), f'{topic}: out of order'
        first, last = in_bag[0], in_bag[-1]
        # rates 100/20/10 Hz over RECORD_S (timers on a noisy VM: allow a third less)
        assert len(in_bag) >= RECORDED_FRACTION_MIN * RECORD_S * {'/tdcr/tendon_tensions': 100,
                                               '/tdcr/motor_commands': 20,
                                               '/tdcr/softening/state': 10}[topic]
        assert in_bag == list(range(first, last + 1)), f'{topic}: gaps in the bag'
        independent = [s for s in recording['received'][topic] if first <= s <= last]
        assert in_bag == independent, topic
        assert contents.counts[topic] == len(independent)


def test_messages_deserialise_with_their_content(recording):
    contents = read_bag(recording['bag'])
    _, state = contents.messages['/tdcr/softening/state'][0]
    assert state.command.stiffness == 10.0  # nested custom type
    assert state.command.tip_angle == pytest.approx(-math.pi / 4)
    _, joints = contents.messages['/tdcr/tendon_tensions'][0]
    assert list(joints.name) == ['tendon_1', 'tendon_2']
    # receive times: increasing, inside the bag's span, spaced like 100 Hz
    stamps = [t for t, _ in contents.messages['/tdcr/tendon_tensions']]
    assert stamps == sorted(stamps)
    assert contents.start_ns <= stamps[0] and stamps[-1] <= contents.end_ns
    mean_period = (stamps[-1] - stamps[0]) / (len(stamps) - 1) * 1e-9
    assert mean_period == pytest.approx(0.01, rel=PERIOD_REL)


def test_qos_and_type_hashes_are_the_graphs(recording):
    contents = read_bag(recording['bag'])
    assert contents.qos['/tdcr/tendon_tensions'].reliable is False
    assert contents.qos['/tdcr/motor_commands'].reliable is True
    assert contents.qos['/tdcr/parameters'] == TopicQos(True, True, 1)
    for topic, rihs in recording['hashes'].items():
        assert contents.type_hashes[topic] == rihs, topic


def test_an_independent_mcap_reader_agrees(recording):
    files = list(recording['bag'].glob('*.mcap'))
    assert len(files) == 1
    counts, seqs = Tally(), {t: [] for t in TOPICS}
    with files[0].open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        stats = {summary.channels[k].topic: v
                 for k, v in summary.statistics.channel_message_counts.items()}
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            assert schema.name == TYPES[channel.topic]
            counts[channel.topic] += 1
            if channel.topic in seqs:
                seqs[channel.topic].append(sequence_number(channel.topic, decoded))
    contents = read_bag(recording['bag'])
    assert dict(counts) == contents.counts == stats
    assert seqs == _bag_sequences(contents)


def test_parameters_and_design_are_in_the_bag(recording):
    contents = read_bag(recording['bag'], topics=['/tdcr/parameters'])
    snapshots = [json.loads(m.data) for _, m in contents.messages['/tdcr/parameters']]
    assert snapshots
    last = snapshots[-1]
    assert last['recorder'] == '/tdcr/recorder'
    rig = last['nodes']['/tdcr/fake_rig']
    assert rig['status'] == 'ok'
    assert rig['parameters']['design.length_m'] == 0.2
    assert rig['parameters']['gain'] == 2.0  # changed after 2 s: /parameter_events
    assert last['design'] == {'source': '/tdcr/fake_rig', 'length_m': 0.2, 'num_disks': 2,
                              'hole_distance_m': 0.008}
    assert 'bag' in recording['output'] and 'closed' in recording['output']


# ------------------------------------------------------------------ replay
def test_replay_publishes_the_bag_back(recording, ros_context):
    contents = read_bag(recording['bag'], deserialize=False)
    topics = {**TOPICS, '/tdcr/parameters': (String, LATCHED_QOS)}
    counter = Counter(ros_context, 'replay_counter', topics)
    try:
        proc = start('tdcr_replay', recording['bag'], '--rate', '2', '--wait-s', '10')
        out = proc.communicate(timeout=TIMEOUT_S + RECORD_S)[0]
        assert proc.returncode == 0, out
        for topic in TOPICS:  # reliable ones acknowledged before the replay exits
            assert counter.wait_for(lambda t=topic: counter.count(t) >= contents.counts[t],
                                    2.0), (topic, counter.count(topic), out)
            assert counter.count(topic) == contents.counts[topic], topic
        bag_seqs = _bag_sequences(read_bag(recording['bag']))
        for topic in TOPICS:
            assert [sequence_number(topic, m) for m in counter.messages(topic)] == \
                bag_seqs[topic]
        assert counter.count('/tdcr/parameters') >= 1
        # recorded timing at twice the speed
        times = counter.times('/tdcr/tendon_tensions')
        stamps = [t for t, _ in read_bag(recording['bag']).messages['/tdcr/tendon_tensions']]
        span_bag = (stamps[-1] - stamps[0]) * 1e-9
        assert times[-1] - times[0] == pytest.approx(span_bag / 2, rel=REPLAY_SPAN_REL,
                                                     abs=REPLAY_SPAN_ABS_S)
        assert f'{sum(contents.counts.values())} messages' in out
    finally:
        counter.close()


def test_replay_rejects_bad_arguments(recording, tmp_path):
    proc = start('tdcr_replay', recording['bag'], '--rate', '0')
    out = proc.communicate(timeout=TIMEOUT_S)[0]
    assert proc.returncode == 2 and '--rate' in out
    proc = start('tdcr_replay', tmp_path / 'missing')
    out = proc.communicate(timeout=TIMEOUT_S)[0]
    assert proc.returncode != 0 and 'missing' in out


def test_recorder_refuses_an_existing_folder(tmp_path):
    proc = start('tdcr_record', '-o', tmp_path)
    out = proc.communicate(timeout=TIMEOUT_S)[0]
    assert proc.returncode == 1 and 'exists' in out


# ------------------------------------------------------------------ the pure core
def test_writer_round_trip_with_a_custom_type(tmp_path):
    registry = TypeRegistry()
    store = registry.typestore
    registry.ensure('tdcr_msgs_py/msg/StabilityMargin')
    cls = store.types['tdcr_msgs_py/msg/StabilityMargin']
    header = store.types['std_msgs/msg/Header'](
        stamp=store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='x')
    path = tmp_path / 'bag'
    with BagWriter(path, registry) as bag:
        bag.add_topic('/tdcr/stability_margin', 'tdcr_msgs_py/msg/StabilityMargin')
        for k in range(3):
            msg = cls(header=header, tension_1=float(k), tension_2=0.0, critical_tension=22.0,
                      margin=22.0 - k, stable=True, converged=True)
            bag.write('/tdcr/stability_margin', 1_000 + k,
                      store.serialize_cdr(msg, 'tdcr_msgs_py/msg/StabilityMargin'))
        with pytest.raises(RecordingError, match='not added'):
            bag.write('/tdcr/other', 0, b'')
        with pytest.raises(RecordingError, match='added already'):
            bag.add_topic('/tdcr/stability_margin', 'tdcr_msgs_py/msg/StabilityMargin')
    assert (path / 'metadata.yaml').is_file()
    contents = read_bag(path)
    assert contents.counts == {'/tdcr/stability_margin': 3}
    assert [m.tension_1 for _, m in contents.messages['/tdcr/stability_margin']] == [0, 1, 2]
    assert [t for t, _ in contents.messages['/tdcr/stability_margin']] == [1000, 1001, 1002]
    assert bag_topics(path)[0].qos == TopicQos()
    with pytest.raises(RecordingError, match='exists'):
        BagWriter(path, registry)


def test_unknown_types_and_paths(tmp_path):
    registry = TypeRegistry(prefixes=[tmp_path])
    with pytest.raises(RecordingError, match='no_such_pkg'):
        registry.ensure('no_such_pkg/msg/Thing')
    with pytest.raises(RecordingError, match='pkg/msg/Name'):
        registry.ensure('JointState')
    with pytest.raises(RecordingError, match='cannot read'):
        read_bag(tmp_path / 'nothing')
    with pytest.raises(ValueError, match='depth'):
        TopicQos(depth=0)
    first = default_bag_path(tmp_path)
    first.mkdir()
    second = default_bag_path(tmp_path)
    assert second != first and second.name.startswith(first.name)
    assert first.name.startswith('tdcr_')
