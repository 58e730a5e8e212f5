"""Second process of test_msgs_dds: echoes every hexapod_msgs type back.

Subscribes /echo_in/<Type> and republishes each message unchanged on /echo_out/<Type>.
"""
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy

import hexapod_msgs.msg as hm

TYPES = ['CartesianSetpoint', 'LegReference', 'LegState', 'ValveCommand',
         'ControllerStatus', 'PlantTruth']
QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


class EchoPeer(Node):
    def __init__(self):
        super().__init__('msg_echo_peer')
        self._pubs = {}
        for name in TYPES:
            cls = getattr(hm, name)
            pub = self.create_publisher(cls, f'/echo_out/{name}', QOS)
            self._pubs[name] = pub
            self.create_subscription(cls, f'/echo_in/{name}', pub.publish, QOS)


def main():
    # Jazzy's rclpy.init() is not a context manager (that came in Kilted).
    rclpy.init()
    node = None
    try:
        node = EchoPeer()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
