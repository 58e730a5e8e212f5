"""A rosbags typestore that knows the hexapod_msgs types (ROS-free).

The .msg files are found through the ament index
(``get_package_share_directory('hexapod_msgs') + '/msg/*.msg'``, i.e. the built
workspace) and, when hexapod_msgs is not installed, in ``src/hexapod_msgs/msg`` of the
repository this file lives in.  They are parsed with ``rosbags.typesys.get_types_from_msg``
and registered on top of ``Stores.ROS2_JAZZY`` (std_msgs, geometry_msgs,
diagnostic_msgs, rosgraph_msgs, ...).  The RIHS01 hashes rosbags computes for them equal
those rosidl writes into ``share/hexapod_msgs/msg/*.json`` (checked for LegState), so
bags written with this store carry the same type hashes as ``ros2 bag record`` would.
"""
from __future__ import annotations

import pathlib

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ['HEXAPOD_TYPES', 'find_msg_dir', 'hexapod_typestore']

#: The hexapod_msgs message types (rosbags names).
HEXAPOD_TYPES = tuple(f'hexapod_msgs/msg/{n}' for n in (
    'CartesianSetpoint', 'LegReference', 'LegState', 'PlantTruth', 'ValveCommand',
    'ControllerStatus'))


def find_msg_dir() -> pathlib.Path:
    """Directory holding hexapod_msgs' ``*.msg`` files (installed share, else the repo)."""
    try:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
        try:
            d = pathlib.Path(get_package_share_directory('hexapod_msgs')) / 'msg'
            if any(d.glob('*.msg')):
                return d
        except (PackageNotFoundError, ValueError, LookupError):
            pass
    except ImportError:
        pass
    repo = pathlib.Path(__file__).resolve().parents[2] / 'hexapod_msgs' / 'msg'
    if any(repo.glob('*.msg')):
        return repo
    raise FileNotFoundError(
        'hexapod_msgs .msg files not found: neither the ament index (build the workspace '
        f'and source install/setup.bash) nor {repo} has them')


def hexapod_typestore(msg_dir: str | pathlib.Path | None = None) -> Typestore:
    """A fresh ``Stores.ROS2_JAZZY`` typestore with every hexapod_msgs type registered."""
    d = pathlib.Path(msg_dir) if msg_dir is not None else find_msg_dir()
    types = {}
    for p in sorted(d.glob('*.msg')):
        types.update(get_types_from_msg(p.read_text(), f'hexapod_msgs/msg/{p.stem}'))
    if not types:
        raise FileNotFoundError(f'no .msg files in {d}')
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(types)
    return store
