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


#: The participant ports Fast-DDS probes per initial peer (the localhost profile's value).
PEER_PORTS_RANGE = 32
#: A writer's heartbeat period, ns (the localhost profile's value; why: its comment).
HEARTBEAT_PERIOD_NS = 100_000_000


def peer_profile_xml(local_address: str, peer_address: str) -> str:
    """A Fast-DDS profile for a graph split over one link: UDPv4 on ``local_address``
    only (this side's end of the link; no shared memory, which two network namespaces of
    one host would share, and no multicast), discovery by unicast to this side's and the
    peer's address.  Same buffers, peer range and writer heartbeat as ``config/fastdds_localhost.xml``."""
    def loc(address: str) -> str:
        return f'<locator><udpv4><address>{address}</address></udpv4></locator>'
    return f'''<?xml version="1.0" encoding="UTF-8" ?>
<!-- hexapod graph split over one link, this side {local_address}, peer {peer_address}: written by hexapod_ros.dds.peer_profile_xml -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hexapod_udpv4_link</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{PEER_PORTS_RANGE}</maxInitialPeersRange>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList><address>{local_address}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hexapod_link_udp" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>hexapod_udpv4_link</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>{loc(local_address)}</metatrafficUnicastLocatorList>
          <initialPeersList>{loc(local_address)}{loc(peer_address)}</initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>{loc(local_address)}</defaultUnicastLocatorList>
      </rtps>
    </participant>
    <data_writer profile_name="hexapod_link_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_PERIOD_NS}</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
'''


def peer_env(env: Mapping[str, str], peer_address: str, profile_path: str | os.PathLike | None) -> dict[str, str]:
    """A copy of ``env`` whose nodes discover this side's and ``peer_address``'s
    participants over one link.

    With Fast-DDS: ``FASTRTPS_DEFAULT_PROFILES_FILE=profile_path`` (written from
    :func:`peer_profile_xml`) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, under
    which rmw_fastrtps (Jazzy) leaves the profile's discovery as it is (it adds
    ``ROS_STATIC_PEERS`` only for LOCALHOST and SUBNET, which keep the shared-memory and
    multicast transports).  With another RMW (``profile_path`` unused, may be None): ROS's
    ``SUBNET`` range and ``ROS_STATIC_PEERS=peer_address``.
    """
    out = dict(env)
    out.pop('ROS_STATIC_PEERS', None)
    if env.get('RMW_IMPLEMENTATION', FASTDDS_RMW) != FASTDDS_RMW:
        out['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        out['ROS_STATIC_PEERS'] = peer_address
        out.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
        return out
    if profile_path is None:
        raise ValueError('peer_env: Fast-DDS needs the generated profile\'s path')
    out['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    out['FASTRTPS_DEFAULT_PROFILES_FILE'] = os.path.abspath(os.fspath(profile_path))
    return out
