"""A stand-in for the rig in its own process (run as a script): publishes

* ``/tdcr/tendon_tensions`` (sensor_msgs/JointState) at 100 Hz, sensor-data QoS;
* ``/tdcr/motor_commands`` (std_msgs/Float64MultiArray) at 20 Hz, reliable;
* ``/tdcr/softening/state`` (tdcr_msgs_py/SofteningState, nests a SofteningCommand) at 10 Hz,
  reliable;

each message carrying its sequence number (``header.frame_id`` or ``data[0]``), so a test can
compare exactly which messages a bag and an independent subscriber got. The node
``/tdcr/fake_rig`` declares ``design.*`` parameters and changes ``gain`` from 1.0 to 2.0 after
``--change-after-s``. Runs until SIGTERM/Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tdcr_model.nodes.runner import spin
from tdcr_msgs_py.msg import SofteningState

RATES_HZ = {'/tdcr/tendon_tensions': 100.0, '/tdcr/motor_commands': 20.0,
            '/tdcr/softening/state': 10.0}
DESIGN = {'design.length_m': 0.2, 'design.num_disks': 2, 'design.hole_distance_m': 0.008}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--change-after-s', type=float, default=2.0)
    options = parser.parse_args(rclpy.utilities.remove_ros_args(sys.argv)[1:])
    rclpy.init()
    node = rclpy.create_node('fake_rig', namespace='tdcr')
    for name, value in DESIGN.items():
        node.declare_parameter(name, value)
    node.declare_parameter('gain', 1.0)
    reliable = QoSProfile(depth=10)
    pubs = {'/tdcr/tendon_tensions': node.create_publisher(
                JointState, '/tdcr/tendon_tensions', qos_profile_sensor_data),
            '/tdcr/motor_commands': node.create_publisher(
                Float64MultiArray, '/tdcr/motor_commands', reliable),
            '/tdcr/softening/state': node.create_publisher(
                SofteningState, '/tdcr/softening/state', reliable)}
    seq = dict.fromkeys(pubs, 0)

    def tensions():
        seq['/tdcr/tendon_tensions'] += 1
        k = seq['/tdcr/tendon_tensions']
        msg = JointState(name=['tendon_1', 'tendon_2'], effort=[1.0 + 1e-3 * k, 2.0])
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = str(k)
        pubs['/tdcr/tendon_tensions'].publish(msg)

    def commands():
        seq['/tdcr/motor_commands'] += 1
        k = seq['/tdcr/motor_commands']
        pubs['/tdcr/motor_commands'].publish(Float64MultiArray(data=[float(k), 0.5, -0.5]))

    def state():
        seq['/tdcr/softening/state'] += 1
        k = seq['/tdcr/softening/state']
        msg = SofteningState(active=True, tension_1=5.0, tension_2=3.0, total_tension=8.0,
                             message='ok')
        msg.header.frame_id = str(k)
        msg.command.tip_angle = -0.7853981633974483
        msg.command.stiffness = 10.0
        pubs['/tdcr/softening/state'].publish(msg)

    node.create_timer(1.0 / RATES_HZ['/tdcr/tendon_tensions'], tensions)
    node.create_timer(1.0 / RATES_HZ['/tdcr/motor_commands'], commands)
    node.create_timer(1.0 / RATES_HZ['/tdcr/softening/state'], state)
    changed = []

    def change_gain():
        if not changed:
            changed.append(True)
            node.set_parameters([Parameter('gain', value=2.0)])

    node.create_timer(options.change_after_s, change_gain)
    print('fake_rig publishing', flush=True)
    spin(node, on_stop=lambda: print(f'fake_rig sent {seq}', flush=True))


if __name__ == '__main__':
    main()
