"""A live view of the platform for Foxglove, without ROS on the viewing side (Foxglove SDK).

:class:`LiveServer` runs the SDK's WebSocket server (protocol ``foxglove.websocket.v1``)
and logs on its channels:

* ``/hexapod/scene``: ``foxglove.SceneUpdate`` (protobuf), one entity ``platform`` in frame
  ``base``: the six legs (lines, coloured by force on the scale of
  :func:`hexapod_tools.scene.force_color`), the twelve joints (spheres, amber near an end
  stop), the base and platform outlines, and ``reference``, the reference pose's
  translucent ghost (:func:`scene_update`);
* ``/hexapod/leg_state``, ``/hexapod/valve_command``, ``/hexapod/controller/status``:
  JSON objects of the messages' fields, under their names (:func:`leg_state_json`, ...), so
  one Foxglove layout plots a bag and the live view (``config/foxglove_layout.json``).

Each message is logged with its sample's stamp (simulated time in lockstep), so Foxglove's
clock follows the run. Binding (:func:`check_bind_host`): loopback only (127.0.0.0/8,
::1, ``localhost``) unless ``allow_remote`` asks for another address: the server has no
authentication. ``hexapod_tools.foxglove_live_node`` feeds it from the ROS graph.
"""
from __future__ import annotations

import ipaddress
import json

import numpy as np

from .scene import (BASE_RGBA, FRAME, GHOST_RGBA, JOINT_DIAMETER_M, JOINT_RGBA, LEG_WIDTH_M, OUTLINE_WIDTH_M,
                    PLATFORM_RGBA, WARNING_RGBA, Scene)

__all__ = ['DEFAULT_PORT', 'SCENE_TOPIC', 'JSON_TOPICS', 'check_bind_host', 'scene_update', 'leg_state_json',
           'valve_command_json', 'controller_status_json', 'LiveServer']

DEFAULT_PORT = 8765
SCENE_TOPIC = '/hexapod/scene'
LEG_STATE_TOPIC = '/hexapod/leg_state'
VALVE_COMMAND_TOPIC = '/hexapod/valve_command'
STATUS_TOPIC = '/hexapod/controller/status'
JSON_TOPICS = (LEG_STATE_TOPIC, VALVE_COMMAND_TOPIC, STATUS_TOPIC)


def check_bind_host(host: str, allow_remote: bool = False) -> str:
    """The address to bind, checked: a loopback address unless ``allow_remote``.

    Parameters
    ----------
    host : str
        An IP address or ``localhost``.
    allow_remote : bool
        Accept any address (also ``0.0.0.0``, every interface).

    Returns
    -------
    str
        ``host``, stripped.

    Raises
    ------
    ValueError
        A non-loopback address without ``allow_remote``, or not an address at all.
    """
    host = str(host).strip()
    if host == 'localhost':
        return host
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        raise ValueError(f'foxglove host {host!r}: not an IP address (or localhost)') from None
    if not address.is_loopback and not allow_remote:
        raise ValueError(f'foxglove host {host!r} is not a loopback address: the live server has no '
                         'authentication and binds to loopback only unless allow_remote is set')
    return host


def _timestamp(t_ns: int):
    from foxglove.messages import Timestamp
    return Timestamp(int(t_ns) // 1_000_000_000, int(t_ns) % 1_000_000_000)


def _color(rgba):
    from foxglove.messages import Color
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _point(p):
    from foxglove.messages import Point3
    return Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _line(kind, points, rgba, thickness_m: float):
    from foxglove.messages import LinePrimitive
    return LinePrimitive(type=kind, thickness=thickness_m, scale_invariant=False,
                         points=[_point(p) for p in points], color=_color(rgba))


def scene_update(scene: Scene, ghost: Scene | None, t_ns: int):
    """The ``foxglove.SceneUpdate`` of ``scene`` (and the reference's ``ghost``) at ``t_ns`` (ns)."""
    from foxglove.messages import LinePrimitiveLineType as LT
    from foxglove.messages import Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Vector3

    stamp = _timestamp(t_ns)
    lines = [_line(LT.LineList, seg, scene.leg_rgba[i], LEG_WIDTH_M) for i, seg in enumerate(scene.leg_segments_m)]
    lines += [_line(LT.LineLoop, scene.base_joints_m, BASE_RGBA, OUTLINE_WIDTH_M),
              _line(LT.LineLoop, scene.platform_joints_m, PLATFORM_RGBA, OUTLINE_WIDTH_M)]
    warn = np.concatenate([scene.near_end_stop, scene.near_end_stop])
    size = Vector3(x=JOINT_DIAMETER_M, y=JOINT_DIAMETER_M, z=JOINT_DIAMETER_M)
    spheres = [SpherePrimitive(pose=Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                                         orientation=Quaternion(w=1.0)), size=size,
                               color=_color(WARNING_RGBA if w else JOINT_RGBA))
               for p, w in zip(np.vstack([scene.base_joints_m, scene.platform_joints_m]), warn)]
    entities = [SceneEntity(timestamp=stamp, frame_id=FRAME, id='platform', lines=lines, spheres=spheres)]
    if ghost is not None:
        entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME, id='reference', lines=[
            _line(LT.LineLoop, ghost.platform_joints_m, GHOST_RGBA, OUTLINE_WIDTH_M),
            _line(LT.LineList, ghost.leg_segments_m.reshape(12, 3), GHOST_RGBA, OUTLINE_WIDTH_M)]))
    return SceneUpdate(entities=entities)


def _floats(a) -> list[float]:
    return [float(v) for v in a]


def leg_state_json(sequence: int, t_ns: int, stroke_m, cap_pressure_pa, rod_pressure_pa, load_force_n) -> dict:
    """The JSON object of one LegState (SI units; per-leg arrays of 6)."""
    return {'sequence': int(sequence), 'stamp_ns': int(t_ns), 'stroke_m': _floats(stroke_m),
            'cap_pressure_pa': _floats(cap_pressure_pa), 'rod_pressure_pa': _floats(rod_pressure_pa),
            'load_force_n': _floats(load_force_n)}


def valve_command_json(sequence: int, t_ns: int, input_v, controller: str) -> dict:
    """The JSON object of one ValveCommand (servo inputs in V)."""
    return {'sequence': int(sequence), 'stamp_ns': int(t_ns), 'input': _floats(input_v),
            'controller': str(controller)}


def controller_status_json(sequence: int, t_ns: int, tracking_error_m, mode: str, safe_state: bool) -> dict:
    """The JSON object of one ControllerStatus (leg tracking errors in m)."""
    return {'sequence': int(sequence), 'stamp_ns': int(t_ns), 'tracking_error_m': _floats(tracking_error_m),
            'mode': str(mode), 'safe_state': bool(safe_state)}


class LiveServer:
    """The Foxglove WebSocket server and its channels, in a context of its own.

    Parameters
    ----------
    host : str
        Bind address, checked by :func:`check_bind_host`.
    port : int
        TCP port (0: any free one; :attr:`port` tells which).
    allow_remote : bool
        Allow a non-loopback ``host``.
    """

    def __init__(self, host: str = '127.0.0.1', port: int = DEFAULT_PORT, allow_remote: bool = False):
        import foxglove
        from foxglove.channels import SceneUpdateChannel

        host = check_bind_host(host, allow_remote)
        if not 0 <= int(port) <= 65535:
            raise ValueError(f'foxglove port must be in 0..65535, got {port!r}')
        self.context = foxglove.Context()
        self.scene = SceneUpdateChannel(SCENE_TOPIC, context=self.context)
        self.json = {t: foxglove.Channel(t, message_encoding='json', context=self.context) for t in JSON_TOPICS}
        try:
            self.server = foxglove.start_server(name='hexapod', host=host, port=int(port), context=self.context)
        except Exception as exc:   # the SDK raises its own error types for a port in use
            raise ValueError(f'foxglove server on {host}:{port}: {exc}') from None

    @property
    def port(self) -> int:
        return self.server.port

    def log_scene(self, scene: Scene, ghost: Scene | None, t_ns: int) -> None:
        self.scene.log(scene_update(scene, ghost, t_ns), log_time=int(t_ns))

    def log_json(self, topic: str, obj: dict) -> None:
        """Log ``obj`` (one of the ``*_json`` objects) on ``topic`` at its ``stamp_ns``."""
        self.json[topic].log(json.dumps(obj).encode(), log_time=obj['stamp_ns'])

    def stop(self) -> None:
        self.server.stop()
