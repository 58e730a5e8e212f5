"""The DDS environment of a graph kept on this machine.

``scripts/env.sh`` applies the same rule for the shell scripts (graph, demo, bench) when
the user has chosen no discovery range; the system tests and the graph bench always use
it.  Reason and measurements: ``config/fastdds_localhost.xml``.
"""
from __future__ import annotations

import os
from typing import Mapping

#: The Fast-DDS profile (in the repository's ``config/``).
PROFILE_FILE = 'fastdds_localhost.xml'
FASTDDS_RMW = 'rmw_fastrtps_cpp'


def localhost_env(env: Mapping[str, str], profile_path: str | os.PathLike) -> dict[str, str]:
    """A copy of ``env`` whose ROS 2 nodes discover only this machine's participants.

    With Fast-DDS (``RMW_IMPLEMENTATION`` unset, the Jazzy default, or
    ``rmw_fastrtps_cpp``): ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` and
    ``FASTRTPS_DEFAULT_PROFILES_FILE=profile_path`` (UDP on the loopback interface, no
    shared-memory transport, whose health check can block a publish ~333 ms when a
    participant joins).  With another RMW: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

    Parameters
    ----------
    env : mapping
        The environment to start from (not modified).
    profile_path : path-like
        ``config/fastdds_localhost.xml``; ``FileNotFoundError`` if it does not exist.
    """
    if env.get('RMW_IMPLEMENTATION', FASTDDS_RMW) != FASTDDS_RMW:
        return ros_localhost_env(env)
    out = dict(env)
    path = os.path.abspath(os.fspath(profile_path))
    if not os.path.isfile(path):
        raise FileNotFoundError(f'Fast-DDS profile {path} does not exist')
    out['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    out['FASTRTPS_DEFAULT_PROFILES_FILE'] = path
    return out


def ros_localhost_env(env: Mapping[str, str]) -> dict[str, str]:
    """A copy of ``env`` with ROS's own ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and
    no Fast-DDS profile (Fast-DDS then keeps its shared-memory transport): for another
    RMW, and for the graph bench's comparison runs."""
    out = dict(env)
    out['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
    return out
