"""The graph's localhost DDS setting (config/fastdds_localhost.xml, hexapod_ros.dds).

Fast-DDS's shared-memory transport can block every publish of a process ~333 ms when a
participant joins (see the profile's comment); the setting replaces it by UDP on the
loopback interface.  Checked here: the rule itself, that a process under it runs no
shared-memory transport threads, and that enough participants for the graph plus a few
``ros2 topic echo`` still all find each other (Fast-DDS's unicast discovery probes only
``maxInitialPeersRange`` participant ports: 4 by default, 32 in the profile).
"""
from __future__ import annotations

import pathlib
import subprocess
import sys
import time

import pytest

from hexapod_ros.dds import PROFILE_FILE, localhost_env

ROOT = pathlib.Path(__file__).resolve().parents[1]
PROFILE = ROOT / 'config' / PROFILE_FILE


def test_the_rule_sets_the_profile_for_fastdds_and_localhost_otherwise(tmp_path):
    base = {'PATH': '/bin', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env = localhost_env(base, PROFILE)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(PROFILE)
    assert base == {'PATH': '/bin', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}     # not modified
    assert localhost_env({'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}, PROFILE)['FASTRTPS_DEFAULT_PROFILES_FILE']
    cyclone = localhost_env({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp',
                             'FASTRTPS_DEFAULT_PROFILES_FILE': '/x.xml'}, PROFILE)
    assert cyclone['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in cyclone
    with pytest.raises(FileNotFoundError, match='no_such.xml'):
        localhost_env({}, tmp_path / 'no_such.xml')


def test_env_sh_applies_the_same_rule_unless_the_user_chose():
    def run(extra: str) -> list[str]:
        cmd = (f'{extra} HEXAPOD_SETUP_ONLY=1 source scripts/env.sh >/dev/null 2>&1; '
               'echo "$ROS_AUTOMATIC_DISCOVERY_RANGE|${FASTRTPS_DEFAULT_PROFILES_FILE:-}"')
        env = {'PATH': '/usr/bin:/bin', 'HOME': '/tmp'}
        out = subprocess.run(['bash', '-c', cmd], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
        return out.stdout.strip().split('|')

    assert run('') == ['SYSTEM_DEFAULT', str(PROFILE)]
    assert run('export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET;') == ['SUBNET', '']
    assert run('export RMW_IMPLEMENTATION=rmw_cyclonedds_cpp;') == ['LOCALHOST', '']


_PEER = r'''
import sys, time
import rclpy
from rclpy.node import Node
from std_msgs.msg import String

name, n_peers, hold_s = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = Node(name)
heard = set()
node.create_subscription(String, '/hexapod_test/hello', lambda m: heard.add(m.data), 10)
pub = node.create_publisher(String, '/hexapod_test/hello', 10)
threads = sorted(open(f'/proc/self/task/{t}/comm').read().strip()
                 for t in __import__('os').listdir('/proc/self/task'))
end = time.monotonic() + hold_s
while time.monotonic() < end:
    pub.publish(String(data=name))
    rclpy.spin_once(node, timeout_sec=0.05)
heard.discard(name)
print('HEARD', ','.join(sorted(heard)), flush=True)
print('THREADS', ','.join(threads), flush=True)
node.destroy_node()
rclpy.shutdown()
'''


@pytest.mark.dds
@pytest.mark.realtime   # ten participants discovering each other within a timeout
def test_many_participants_all_find_each_other_without_shared_memory(ros_env):
    # 10 participants: the five graph nodes, the recorder, a bench listener and three
    # `ros2 topic echo`s would be this many.  Each must hear every other one.
    n = 10
    assert ros_env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(PROFILE)
    procs = []
    for i in range(n):
        procs.append(subprocess.Popen([sys.executable, '-c', _PEER, f'peer{i}', str(n), '12.0'], env=ros_env,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        time.sleep(0.1)
    outs = [p.communicate(timeout=60)[0] for p in procs]
    names = {f'peer{i}' for i in range(n)}
    for i, out in enumerate(outs):
        lines = dict(line.split(' ', 1) for line in out.splitlines() if line.startswith(('HEARD ', 'THREADS ')))
        assert procs[i].returncode == 0, out
        heard = set(filter(None, lines['HEARD'].split(',')))
        assert heard == names - {f'peer{i}'}, f'peer{i} heard only {sorted(heard)}'
        threads = lines['THREADS'].split(',')
        assert not [t for t in threads if t.startswith('dds.shm')], f'shared-memory threads in peer{i}: {threads}'
        assert [t for t in threads if t.startswith('dds.udp')], f'no UDP receive threads in peer{i}: {threads}'
