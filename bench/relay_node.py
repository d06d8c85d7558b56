#!/usr/bin/env python3
"""The latency baseline: a bare rclpy relay with jacobian_node's executor, QoS and message sizes.

Subscribes ``joint_states`` and, for each message, publishes a Float64MultiArray of 6 x n zeros on
``~/jacobian`` (n = number of names) and the stamp on ``~/pose`` -- no kinematics at all.
"""
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from manipulator_node_common.node_main import main_for


class Relay(Node):
    NODE_NAME = 'relay_node'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(Float64MultiArray, '~/jacobian', qos)
        self.pub_pose = self.create_publisher(PoseStamped, '~/pose', qos)
        self.create_subscription(JointState, 'joint_states', self.relay, qos)

    def relay(self, msg):
        self.pub.publish(Float64MultiArray(data=[0.0] * (6 * len(msg.name))))
        pose = PoseStamped()
        pose.header.stamp = msg.header.stamp
        self.pub_pose.publish(pose)


main = main_for(Relay)

if __name__ == '__main__':
    main()
