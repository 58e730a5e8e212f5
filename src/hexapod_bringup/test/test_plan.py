"""hexapod_bringup.plan: the node set, arguments and start gates of each role and mode
(the values scripts/graph.sh computed by shell arithmetic, as literals), and the
validation of the options. No ROS."""
from __future__ import annotations

import pathlib

import pytest

from hexapod_bringup.plan import RECORDER_NICE, GraphOptions, plan, requested_rt_priority

ROOT = pathlib.Path('/ws')                        # plan only joins paths below it
SCENARIO = pathlib.Path('/ws/config/scenarios/paper_sim.yaml')


def _plan(tmp_path=None, rt_priority=0, **kw):
    root = ROOT if tmp_path is None else tmp_path
    return plan(GraphOptions(SCENARIO, **kw), root=root, rt_priority=rt_priority)


def _names(p):
    return [n.executable for n in p.nodes]


def _gate_params(p):
    """executable -> {parameter: value} of its gates, as passed on the command line."""
    return {n.executable: dict(n.gates.parameters()) for n in p.nodes}


@pytest.mark.parametrize('role, bag, names', [
    ('all', None, ['plant_node', 'kinematics_node', 'controller_node', 'trajectory_node', 'markers_node']),
    ('all', '/nonexistent/bag', ['plant_node', 'kinematics_node', 'controller_node', 'trajectory_node',
                                 'markers_node', 'recorder_node']),
    ('target', None, ['plant_node', 'kinematics_node', 'controller_node']),
    ('host', None, ['trajectory_node', 'markers_node']),
    ('host', '/nonexistent/bag', ['trajectory_node', 'markers_node', 'recorder_node']),
])
def test_node_set_per_role(role, bag, names):
    p = _plan(role=role, bag=bag)
    assert _names(p) == names
    assert [n.package for n in p.nodes] == [
        {'plant_node': 'hexapod_plant', 'kinematics_node': 'hexapod_kinematics',
         'controller_node': 'hexapod_control', 'trajectory_node': 'hexapod_kinematics',
         'markers_node': 'hexapod_tools', 'recorder_node': 'hexapod_tools'}[x] for x in names]
    # only the recorder is ended after the others
    assert [n.executable for n in p.nodes if n.stop_last] == (['recorder_node'] if bag else [])


def test_lockstep_gates_without_recorder():
    assert _gate_params(_plan(mode='lockstep')) == {
        'plant_node': {
            'lockstep.required_subscribers':
                "['/hexapod/leg_state:2','/hexapod/leg_reference:1','/hexapod/setpoint:2','/clock:3',"
                "'/hexapod/plant/truth:1']",
            'realtime.required_subscribers': "['/hexapod/leg_state:2','/hexapod/plant/truth:0','/hexapod/leg_reference:1']",
            'lockstep.expected_subscribers': "['/hexapod/leg_state:2','/hexapod/plant/truth:0','/clock:3']"},
        'kinematics_node': {
            'lockstep.expected_subscribers': "['/hexapod/leg_reference:1','/hexapod/pose_estimate:0']"},
        'controller_node': {
            'lockstep.expected_subscribers': "['/hexapod/valve_command:1','/hexapod/controller/status:0']"},
        'trajectory_node': {'lockstep.expected_subscribers': "['/hexapod/setpoint:2']"},
        'markers_node': {'lockstep.expected_subscribers': "['/hexapod/markers:0']"},
    }


def test_lockstep_gates_with_recorder():
    assert _gate_params(_plan(mode='lockstep', bag='/nonexistent/bag')) == {
        'plant_node': {
            'lockstep.required_subscribers':
                "['/hexapod/leg_state:3','/hexapod/leg_reference:2','/hexapod/setpoint:3','/clock:4',"
                "'/hexapod/plant/truth:2']",
            'realtime.required_subscribers': "['/hexapod/leg_state:4','/hexapod/plant/truth:1','/hexapod/leg_reference:2']",
            'lockstep.expected_subscribers': "['/hexapod/leg_state:3','/hexapod/plant/truth:1','/clock:4']"},
        'kinematics_node': {
            'lockstep.expected_subscribers': "['/hexapod/leg_reference:2','/hexapod/pose_estimate:1']"},
        'controller_node': {
            'lockstep.expected_subscribers': "['/hexapod/valve_command:2','/hexapod/controller/status:1']"},
        'trajectory_node': {'lockstep.expected_subscribers': "['/hexapod/setpoint:3']"},
        'markers_node': {'lockstep.expected_subscribers': "['/hexapod/markers:1']"},
        'recorder_node': {
            'transient_local_topics': "['/hexapod/run_info','/hexapod/setpoint','/hexapod/leg_reference',"
                                      "'/hexapod/leg_state','/hexapod/plant/truth','/hexapod/valve_command',"
                                      "'/hexapod/controller/status','/hexapod/pose_estimate','/clock',"
                                      "'/hexapod/markers']"},
    }


def test_realtime_gates_without_recorder():
    assert _gate_params(_plan(mode='realtime')) == {
        'plant_node': {
            'lockstep.required_subscribers':
                "['/hexapod/leg_state:2','/hexapod/leg_reference:1','/hexapod/setpoint:1','/clock:3',"
                "'/hexapod/plant/truth:0']",
            'realtime.required_subscribers': "['/hexapod/leg_state:2','/hexapod/plant/truth:0','/hexapod/leg_reference:1']",
            'realtime.wait_for_ready': "['/hexapod/controller/ready','/hexapod/kinematics/ready']"},
        'kinematics_node': {
            'realtime.expected_subscribers': "['/hexapod/leg_reference:1','/hexapod/pose_estimate:0']",
            'realtime.expected_publishers': "['/hexapod/setpoint:1']"},
        'controller_node': {
            'realtime.expected_subscribers': "['/hexapod/valve_command:1','/hexapod/controller/status:0']",
            'realtime.expected_publishers': "['/hexapod/leg_state:1','/hexapod/leg_reference:1']"},
        'trajectory_node': {'wait_for_subscribers': '1'},
    }


def test_realtime_gates_with_recorder():
    rec = _gate_params(_plan(mode='realtime', bag='/nonexistent/bag'))
    assert rec == {
        'plant_node': {
            'lockstep.required_subscribers':
                "['/hexapod/leg_state:3','/hexapod/leg_reference:2','/hexapod/setpoint:2','/clock:4',"
                "'/hexapod/plant/truth:1']",
            'realtime.required_subscribers': "['/hexapod/leg_state:4','/hexapod/plant/truth:1','/hexapod/leg_reference:2']",
            'realtime.wait_for_ready':
                "['/hexapod/controller/ready','/hexapod/kinematics/ready','/hexapod/recorder/ready']"},
        'kinematics_node': {
            'realtime.expected_subscribers': "['/hexapod/leg_reference:2','/hexapod/pose_estimate:1']",
            'realtime.expected_publishers': "['/hexapod/setpoint:1']"},
        'controller_node': {
            'realtime.expected_subscribers': "['/hexapod/valve_command:2','/hexapod/controller/status:1']",
            'realtime.expected_publishers': "['/hexapod/leg_state:1','/hexapod/leg_reference:1']"},
        'trajectory_node': {'wait_for_subscribers': '2'},
        'recorder_node': {
            'transient_local_topics': "['/hexapod/run_info']",
            'ready_publishers': "['/hexapod/setpoint:1','/hexapod/leg_reference:1','/hexapod/leg_state:1',"
                                "'/hexapod/plant/truth:1','/hexapod/valve_command:1',"
                                "'/hexapod/controller/status:1','/hexapod/pose_estimate:1']"},
    }
    # a target whose host records: the same target gates, no recorder here
    target = _gate_params(_plan(mode='realtime', role='target', expect_recorder=True))
    assert target == {k: v for k, v in rec.items() if k in ('plant_node', 'kinematics_node', 'controller_node')}


def test_gates_as_data():
    p = _plan(mode='lockstep', bag='/nonexistent/bag')
    plant = p.node('plant_node').gates
    assert plant.lockstep_required_subscribers == {'/hexapod/leg_state': 3, '/hexapod/leg_reference': 2,
                                                   '/hexapod/setpoint': 3, '/clock': 4, '/hexapod/plant/truth': 2}
    assert plant.wait_for_ready is None
    assert p.node('trajectory_node').gates.wait_for_subscribers is None


def test_full_arguments_lockstep(tmp_path):
    (tmp_path / 'config').mkdir()
    (tmp_path / 'config' / 'controller_node.yaml').write_text('controller_node: {}\n')
    geometry = f'{tmp_path}/config/geometry.yaml'
    p = _plan(tmp_path, mode='lockstep', controller='pid', duration_s=3, bag='/nonexistent/bag')
    args = {n.executable: n.arguments for n in p.nodes}
    assert args['plant_node'] == (
        '--ros-args', '--params-file', geometry, '-p', 'clock_mode:=lockstep',
        '-p', f'scenario_file:={SCENARIO}', '-p', 'duration_s:=3.000000',
        '-p', "lockstep.required_subscribers:=['/hexapod/leg_state:3','/hexapod/leg_reference:2','/hexapod/setpoint:3',"
              "'/clock:4','/hexapod/plant/truth:2']",
        '-p', "realtime.required_subscribers:=['/hexapod/leg_state:4','/hexapod/plant/truth:1','/hexapod/leg_reference:2']",
        '-p', "lockstep.expected_subscribers:=['/hexapod/leg_state:3','/hexapod/plant/truth:1','/clock:4']")
    assert args['kinematics_node'] == (
        '--ros-args', '--params-file', geometry, '-p', 'use_sim_time:=true',
        '-p', "lockstep.expected_subscribers:=['/hexapod/leg_reference:2','/hexapod/pose_estimate:1']")
    assert args['controller_node'] == (
        '--ros-args', '--params-file', geometry, '--params-file', f'{tmp_path}/config/controller_node.yaml',
        '-p', 'use_sim_time:=true', '-p', 'clock_mode:=lockstep', '-p', 'mode:=pid',
        '-p', f'scenario_file:={SCENARIO}',
        '-p', "lockstep.expected_subscribers:=['/hexapod/valve_command:2','/hexapod/controller/status:1']")
    assert args['trajectory_node'] == (
        '--ros-args', '-p', 'use_sim_time:=true', '-p', 'clock_mode:=lockstep', '-p', f'scenario_file:={SCENARIO}',
        '-p', 'duration_s:=3.000000', '-p', "lockstep.expected_subscribers:=['/hexapod/setpoint:3']")
    assert args['markers_node'] == (
        '--ros-args', '--params-file', geometry, '-p', 'use_sim_time:=true',
        '-p', "lockstep.expected_subscribers:=['/hexapod/markers:1']")
    assert args['recorder_node'][:5] == ('--ros-args', '-p', 'use_sim_time:=false', '-p', 'bag_path:=/nonexistent/bag')


def test_markers_node_where_and_when():
    """By default in lockstep on the side that has the trajectory; in realtime only when asked,
    without gates; the plant waits for it in lockstep only when it is of its own graph."""
    assert 'markers_node' not in _names(_plan(mode='realtime'))
    assert 'markers_node' not in _names(_plan(mode='lockstep', markers=False))
    assert 'markers_node' not in _names(_plan(mode='lockstep', role='target'))
    rt = _plan(mode='realtime', markers=True, bag='/nonexistent/bag')
    assert rt.node('markers_node').priority == 0 and _gate_params(rt)['markers_node'] == {}
    assert 'use_sim_time:=false' in rt.node('markers_node').ros_args
    off = _plan(mode='lockstep', markers=False).node('plant_node').gates.lockstep_required_subscribers
    assert off['/hexapod/setpoint'] == 1 and off['/hexapod/plant/truth'] == 0
    host = _plan(mode='lockstep', role='host')
    assert 'markers_node' in _names(host)
    target = _plan(mode='lockstep', role='target').node('plant_node').gates.lockstep_required_subscribers
    assert target['/hexapod/plant/truth'] == 0 and target['/hexapod/setpoint'] == 1
    assert GraphOptions(SCENARIO, mode='realtime').markers is False
    assert GraphOptions(SCENARIO).markers is True


def test_foxglove_live_node_on_request():
    assert 'foxglove_live' not in _names(_plan())
    p = _plan(mode='realtime', foxglove_port=9001)
    node = p.node('foxglove_live')
    assert node.package == 'hexapod_tools' and node.priority == 0 and _gate_params(p)['foxglove_live'] == {}
    assert node.ros_args == ('--params-file', '/ws/config/geometry.yaml', '-p', 'use_sim_time:=false',
                             '-p', 'port:=9001')
    assert 'foxglove_live' not in _names(_plan(role='target', foxglove_port=9001))


def test_realtime_arguments_keep_the_reference_running():
    p = _plan(mode='realtime', duration_s=2.5)
    # the plant's clock ends a realtime run: only the plant gets the duration
    assert '-p' in p.node('plant_node').ros_args and 'duration_s:=2.500000' in p.node('plant_node').ros_args
    assert not any(a.startswith('duration_s') for a in p.node('trajectory_node').ros_args)
    assert 'use_sim_time:=false' in p.node('kinematics_node').ros_args
    # without config/controller_node.yaml (ROOT does not exist) a single params file
    assert p.node('controller_node').ros_args.count('--params-file') == 1


@pytest.mark.parametrize('role, bag, expected', [
    ('all', None, {'plant_node': 50, 'controller_node': 49, 'kinematics_node': 48, 'trajectory_node': 47}),
    ('all', '/nonexistent/bag', {'plant_node': 50, 'controller_node': 49, 'kinematics_node': 48,
                                 'trajectory_node': 47, 'recorder_node': 0}),
    ('host', '/nonexistent/bag', {'trajectory_node': 47, 'recorder_node': 0}),
    ('target', None, {'plant_node': 50, 'controller_node': 49, 'kinematics_node': 48}),
])
def test_fifo_priorities(role, bag, expected):
    p = _plan(rt_priority=50, mode='realtime', role=role, bag=bag)
    assert {n.executable: n.priority for n in p.nodes} == expected
    assert all(n.priority == 0 for n in _plan(mode='realtime', role=role, bag=bag).nodes)
    # the lowest priority: the reference source at 3 - 3 = 0, the normal policy, the recorder too
    low = _plan(rt_priority=3, mode='realtime', bag='/nonexistent/bag')
    assert low.node('trajectory_node').priority == 0 and low.node('recorder_node').priority == 0
    # the recorder ahead of ordinary work where the FIFO policy (so a negative nice) is
    # permitted; every other node, and all of them without it, at the default nice
    nice = {n.executable: n.nice for n in p.nodes}
    assert nice == {k: (RECORDER_NICE if k == 'recorder_node' else 0) for k in expected}
    assert all(n.nice == 0 for n in _plan(mode='realtime', role=role, bag=bag).nodes)


def test_the_command_runs_a_node_under_its_policy_and_nice_value():
    from hexapod_bringup.graph import command
    p = _plan(rt_priority=50, mode='realtime', bag='/nonexistent/bag')
    ros2 = '/opt/ros/jazzy/bin/ros2'
    assert command(p.node('plant_node'), ROOT, ros2)[:6] == [ros2, 'run', 'hexapod_plant', 'plant_node',
                                                             '--sched-fifo', '50']
    assert command(p.node('controller_node'), ROOT, ros2)[4:7] == ['--sched-fifo', '49', '--ros-args']
    assert command(p.node('recorder_node'), ROOT, ros2)[:4] == [ros2, 'run', '--prefix', f'nice -n {RECORDER_NICE}']
    assert command(p.node('trajectory_node'), ROOT, ros2)[2:6] == ['hexapod_kinematics', 'trajectory_node',
                                                                   '--sched-fifo', '47']
    assert command(_plan(mode='realtime', bag='/nonexistent/bag').node('recorder_node'), ROOT, ros2)[:3] == \
        [ros2, 'run', 'hexapod_tools']


@pytest.mark.parametrize('kw, n', [
    ({'mode': 'lockstep'}, 0), ({'mode': 'lockstep', 'rt_priority': 60}, 0),
    ({'mode': 'realtime'}, 50), ({'mode': 'realtime', 'rt_priority': 'off'}, 0),
    ({'mode': 'realtime', 'rt_priority': '7'}, 7), ({'mode': 'realtime', 'rt_priority': 99}, 99),
])
def test_requested_rt_priority(kw, n):
    assert requested_rt_priority(GraphOptions(SCENARIO, **kw)) == n


@pytest.mark.parametrize('kw, ends_when', [
    ({'mode': 'lockstep', 'duration_s': 3.0}, 'plant'),
    ({'mode': 'realtime', 'duration_s': 3.0}, 'plant'),
    ({'mode': 'realtime', 'duration_s': 3.0, 'role': 'target'}, 'plant'),
    ({'mode': 'realtime', 'duration_s': 3.0, 'role': 'host'}, 'target'),
    ({'mode': 'lockstep', 'duration_s': 3.0, 'role': 'host'}, 'target'),
    ({'mode': 'realtime', 'role': 'host'}, 'target'),
    ({'mode': 'lockstep'}, 'interrupt'),
    ({'mode': 'realtime'}, 'interrupt'),
])
def test_how_a_run_ends(kw, ends_when):
    assert _plan(**kw).ends_when == ends_when


def test_the_host_ends_with_the_target():
    """Host side: the trajectory node ends once the three target nodes stated their end;
    realtime with a duration the runner gives up 60 s after it; nowhere else."""
    host = _plan(mode='realtime', duration_s=3.0, role='host')
    assert "end_with_writers:=['plant_node','kinematics_node','controller_node']" in \
        host.node('trajectory_node').ros_args
    assert host.give_up_s == 63.0
    assert _plan(mode='realtime', role='host').give_up_s is None        # no duration: the target's end only
    assert _plan(mode='lockstep', duration_s=3.0, role='host').give_up_s is None   # simulated time
    for role in ('all', 'target'):
        p = _plan(mode='realtime', duration_s=3.0, role=role)
        assert p.give_up_s is None
        assert not any('end_with_writers' in a for n in p.nodes for a in n.ros_args)


def test_peer_is_an_ipv4_address_of_another_machine():
    assert GraphOptions(SCENARIO, peer=' 10.77.0.2 ').peer == '10.77.0.2'
    assert GraphOptions(SCENARIO).peer is None
    with pytest.raises(ValueError, match="--peer must be the other side's IPv4 address, got 'host-b'"):
        GraphOptions(SCENARIO, peer='host-b')
    for bad in ('127.0.0.1', '0.0.0.0', '239.255.0.1'):
        with pytest.raises(ValueError, match=f"--peer must be the unicast address of another machine, got '{bad}'"):
            GraphOptions(SCENARIO, peer=bad)


def test_peer_environment_and_profile(tmp_path):
    """--peer: Fast-DDS gets the generated profile under SYSTEM_DEFAULT (the range under
    which rmw_fastrtps leaves a profile's discovery alone); another RMW gets SUBNET and
    ROS_STATIC_PEERS; the local address is the one on the route to the peer."""
    import xml.etree.ElementTree as ET

    from hexapod_bringup.graph import GraphError, local_address_towards, node_environment
    from hexapod_ros.dds import peer_profile_xml

    base = {'ROS_STATIC_PEERS': '1.2.3.4', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env = node_environment(ROOT, base, peer='10.77.0.2', peer_profile=tmp_path / 'p.xml')
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'p.xml')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT' and 'ROS_STATIC_PEERS' not in env
    other = node_environment(ROOT, {**base, 'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp',
                                    'FASTRTPS_DEFAULT_PROFILES_FILE': '/x.xml'}, peer='10.77.0.2')
    assert other['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET' and other['ROS_STATIC_PEERS'] == '10.77.0.2'
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in other
    ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.fromstring(peer_profile_xml('10.77.0.1', '10.77.0.2'))
    addr = lambda path: [a.text for a in root.findall(path + '//d:address', ns)]   # noqa: E731
    assert addr('.//d:interfaceWhiteList') == ['10.77.0.1']
    assert addr('.//d:initialPeersList') == ['10.77.0.1', '10.77.0.2']
    assert addr('.//d:metatrafficUnicastLocatorList') == ['10.77.0.1']
    assert addr('.//d:defaultUnicastLocatorList') == ['10.77.0.1']
    assert root.find('.//d:useBuiltinTransports', ns).text == 'false'      # no shared memory
    # the same buffers, peer range and writer heartbeat as the one-machine profile
    local = ET.parse(pathlib.Path(__file__).resolve().parents[3] / 'config' / 'fastdds_localhost.xml').getroot()
    for tag in ('sendBufferSize', 'receiveBufferSize', 'maxInitialPeersRange'):
        assert root.find(f'.//d:{tag}', ns).text == local.find(f'.//d:{tag}', ns).text, tag
    for profile in (root, local):
        writer = profile.find('.//d:data_writer', ns)
        assert writer.get('is_default_profile') == 'true'
        assert writer.find('.//d:heartbeatPeriod/d:sec', ns).text == '0'
        assert writer.find('.//d:heartbeatPeriod/d:nanosec', ns).text == '100000000'
    with pytest.raises(GraphError, match='is an address of this machine'):
        local_address_towards('127.0.0.2')


@pytest.mark.parametrize('kw, message', [
    ({'controller': 'lqr'}, "--controller must be ncfs, ncfo or pid, got 'lqr'"),
    ({'mode': 'fast'}, "--mode must be lockstep or realtime, got 'fast'"),
    ({'role': 'both'}, "--role must be all, target or host, got 'both'"),
    ({'rt_priority': 2}, '--rt-priority must be auto, off or 3..99, got 2'),
    ({'rt_priority': 100}, '--rt-priority must be auto, off or 3..99, got 100'),
    ({'rt_priority': 'high'}, "--rt-priority must be auto, off or 3..99, got 'high'"),
    ({'duration_s': -1.0}, '--duration must be a number of seconds > 0, got -1.0'),
    ({'duration_s': 0.0}, '--duration must be a number of seconds > 0, got 0.0'),
    ({'duration_s': float('nan')}, '--duration must be a number of seconds > 0, got nan'),
    ({'bag': '/nonexistent/bag', 'role': 'target'}, '--bag records on the host side: use --role host or all'),
    ({'keep_going': 'yes'}, "--keep-going is a flag (bool), got 'yes'"),
    ({'markers': 'yes'}, "--markers is a flag (bool), got 'yes'"),
    ({'foxglove_port': 0}, '--foxglove must be a TCP port in 1..65535, got 0'),
    ({'foxglove_port': 70000}, '--foxglove must be a TCP port in 1..65535, got 70000'),
])
def test_invalid_options_name_the_option(kw, message):
    with pytest.raises(ValueError) as err:
        GraphOptions(SCENARIO, **kw)
    assert str(err.value) == message


def test_an_existing_bag_directory_is_refused(tmp_path):
    with pytest.raises(ValueError, match=f'--bag: bag directory {tmp_path} already exists'):
        GraphOptions(SCENARIO, bag=tmp_path)


def test_options_are_frozen_and_normalised():
    o = GraphOptions(str(SCENARIO), duration_s=3, rt_priority='42', bag='/nonexistent/bag', log_dir='/tmp/x')
    assert o.scenario == SCENARIO and o.duration_s == 3.0 and isinstance(o.duration_s, float)
    assert o.rt_priority == 42 and o.bag == pathlib.Path('/nonexistent/bag') and o.log_dir == pathlib.Path('/tmp/x')
    assert o.recording and GraphOptions(SCENARIO, expect_recorder=True).recording
    assert not GraphOptions(SCENARIO).recording
    with pytest.raises(AttributeError):
        o.mode = 'realtime'


def test_printed_command_line_is_the_command_and_its_environment():
    """What the runner prints for a node, pasted into a shell, is the same argv under the
    same environment changes: quoted arguments (lists, spaces) and ``env -u``/``NAME=``."""
    import shlex

    from hexapod_bringup.graph import command, shell_line
    p = _plan(mode='realtime', rt_priority=50)
    base = {'HOME': '/root', 'FASTRTPS_DEFAULT_PROFILES_FILE': '/x.xml', 'ROS_DOMAIN_ID': '7'}
    env = {'HOME': '/root', 'ROS_DOMAIN_ID': '42', 'PYTHONUNBUFFERED': '1', 'X': "it's a value"}
    mangled = [n.executable for n in p.nodes
               if any("['" in a or ' ' in a for a in command(n, ROOT, '/opt/ros/jazzy/bin/ros2'))]
    assert 'kinematics_node' in mangled and 'controller_node' in mangled, mangled   # lists a shell would split
    for node in p.nodes:
        cmd = command(node, ROOT, '/opt/ros/jazzy/bin/ros2')
        argv = shlex.split(shell_line(cmd, env, base))
        assert argv == ['env', '-u', 'FASTRTPS_DEFAULT_PROFILES_FILE', 'PYTHONUNBUFFERED=1',
                        'ROS_DOMAIN_ID=42', "X=it's a value"] + cmd
    assert shlex.split(shell_line(['a b'], base, base)) == ['a b']   # nothing changed: no env prefix
