"""Shared fixtures of the system tests: a ROS domain of their own, process helpers."""
from __future__ import annotations

import fcntl
import os
import pathlib
import tempfile

import pytest


_LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / 'hexapod-ros-domains'


def _claim_domain_id() -> tuple[int, object]:
    """Claim a ROS_DOMAIN_ID no other cooperating test run on this machine holds.

    FastDDS maps domain ids 0..101 to UDP ports on Linux; 0 is the users' default, so
    tests use 1..101. The claim is an flock held for the whole pytest session.
    """
    _LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() % 101
    for k in range(101):
        domain = 1 + (start + k) % 101
        fh = open(_LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return domain, fh
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..101 on this machine')


_PROFILE = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'fastdds_localhost.xml'


@pytest.fixture(scope='session')
def ros_domain_id() -> int:
    """The session's domain; this process's DDS set to the graph's localhost setting
    (``hexapod_ros.dds.localhost_env``) before the first rclpy context."""
    from hexapod_ros.dds import localhost_env

    domain, fh = _claim_domain_id()
    os.environ.update(localhost_env(os.environ, _PROFILE))
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    yield domain
    fh.close()


@pytest.fixture(scope='session')
def ros_env(ros_domain_id) -> dict[str, str]:
    """Environment for child processes: same domain, the same localhost DDS setting."""
    from hexapod_ros.dds import localhost_env

    env = localhost_env(os.environ, _PROFILE)
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def rclpy_context(ros_domain_id):
    """An initialised rclpy context in the test's domain, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    ctx.try_shutdown()


_CAPACITY = []    # the session's one measurement (rt_capacity.Capacity), made when first needed


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """A ``realtime_graph`` test skips, before its fixtures start anything, where this machine
    cannot hold the realtime graph within the kernel's real-time budget (:mod:`rt_capacity`)."""
    if item.get_closest_marker('realtime_graph') is None:
        return
    if not _CAPACITY:
        import rt_capacity
        from hexapod_ros.dds import localhost_env

        domain, fh = _claim_domain_id()
        try:
            env = localhost_env(os.environ, _PROFILE)
            env.update(ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
            log_dir = pathlib.Path(tempfile.mkdtemp(prefix='rt_capacity_'))
            _CAPACITY.append(rt_capacity.measure(env, log_dir))
        finally:
            fh.close()
        cap = _CAPACITY[0]
        item.config.get_terminal_writer().line(
            f'\n[rt_capacity] the realtime_graph tests {"run" if cap.holds else "skip"}: {cap.figures}')
    if not _CAPACITY[0].holds:
        pytest.skip(_CAPACITY[0].reason)

