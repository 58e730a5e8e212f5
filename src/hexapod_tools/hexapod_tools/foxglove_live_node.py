"""foxglove_live: the graph's platform and main signals on a Foxglove WebSocket server.

``ros2 run hexapod_tools foxglove_live [--ros-args -p port:=8765]`` or
``scripts/graph.sh --foxglove [PORT]``; open Foxglove, "Open connection",
``ws://127.0.0.1:8765`` (no ROS needed on the viewing side). Reads PlantTruth and the
setpoint (the scene, ~``rate_hz`` a second of the truth's stamps), LegState,
ValveCommand and ControllerStatus through shallow queues
(:func:`hexapod_ros.qos.viewer_input_qos`: best effort in realtime) and logs them through
:class:`hexapod_tools.live_view.LiveServer` (channels and binding rule there).

Parameters (read-only): ``host`` (``127.0.0.1``; a non-loopback address is refused
unless ``allow_remote``), ``port`` (8765; 0: any free one, logged), ``allow_remote``
(false), ``rate_hz`` (30), ``force_max_n`` (10 kN), ``stroke_margin_m`` (0.01 m),
``geometry.*``.
"""
from __future__ import annotations

from rclpy.node import Node

from hexapod_kinematics.warmup import warm_up
from hexapod_msgs.msg import CartesianSetpoint, ControllerStatus, LegState, PlantTruth, ValveCommand
from hexapod_ros import topics
from hexapod_ros.params import declare
from hexapod_ros.qos import viewer_input_qos
from hexapod_ros.spin import run
from hexapod_ros.stamps import stamp_ns

from .live_view import (DEFAULT_PORT, LEG_STATE_TOPIC, STATUS_TOPIC, VALVE_COMMAND_TOPIC, LiveServer,
                        controller_status_json, leg_state_json, valve_command_json)
from .view_params import declare_scene_feed


class FoxgloveLiveNode(Node):
    def __init__(self):
        super().__init__('foxglove_live')
        host = declare(self, 'host', '127.0.0.1', 'Address the WebSocket server binds to (loopback unless '
                       'allow_remote).', read_only=True)
        port = declare(self, 'port', DEFAULT_PORT, 'TCP port of the WebSocket server (0: any free one).',
                       read_only=True, min_value=0, max_value=65535)
        remote = declare(self, 'allow_remote', False, 'Allow a non-loopback host (the server has no '
                         'authentication).', read_only=True)
        self.feed = declare_scene_feed(self)
        self.live = LiveServer(host, port, remote)
        viewer_qos = viewer_input_qos(bool(self.get_parameter('use_sim_time').value))
        self.create_subscription(PlantTruth, topics.PLANT_TRUTH, self._on_truth, viewer_qos)
        self.create_subscription(CartesianSetpoint, topics.SETPOINT, self._on_setpoint, viewer_qos)
        self.create_subscription(LegState, topics.LEG_STATE, self._on_leg_state, viewer_qos)
        self.create_subscription(ValveCommand, topics.VALVE_COMMAND, self._on_command, viewer_qos)
        self.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, self._on_status, viewer_qos)
        self.get_logger().info(f'foxglove server on ws://{host}:{self.live.port}')

    def _on_setpoint(self, msg: CartesianSetpoint) -> None:
        self._log_scenes(self.feed.on_reference(stamp_ns(msg.header.stamp), msg.pose))

    def _on_truth(self, msg: PlantTruth) -> None:
        self._log_scenes(self.feed.on_truth(stamp_ns(msg.header.stamp), msg))

    def _log_scenes(self, scenes) -> None:
        for truth, scene, ghost in scenes:
            self.live.log_scene(scene, ghost, stamp_ns(truth.header.stamp))

    def _on_leg_state(self, msg: LegState) -> None:
        self.live.log_json(LEG_STATE_TOPIC, leg_state_json(
            msg.sequence, stamp_ns(msg.header.stamp), msg.stroke_m, msg.cap_pressure_pa, msg.rod_pressure_pa,
            msg.load_force_n))

    def _on_command(self, msg: ValveCommand) -> None:
        self.live.log_json(VALVE_COMMAND_TOPIC, valve_command_json(
            msg.sequence, stamp_ns(msg.header.stamp), msg.input, msg.controller))

    def _on_status(self, msg: ControllerStatus) -> None:
        self.live.log_json(STATUS_TOPIC, controller_status_json(
            msg.sequence, stamp_ns(msg.header.stamp), msg.tracking_error_m, msg.mode, msg.safe_state))

    def destroy_node(self):
        self.live.stop()
        return super().destroy_node()


def main(args=None):
    return run(FoxgloveLiveNode, args, warm_up=warm_up)


if __name__ == '__main__':
    raise SystemExit(main())
