"""Fixtures of the hexapod_tools tests.

The ROS-domain fixtures (``ros_domain_id``, ``ros_env``, ``rclpy_context``) are imported
from the repository's ``tests/conftest.py`` (not duplicated).  When hexapod_tools or
hexapod_control are not installed (running from source), their source directories are
put on ``sys.path``.
"""
from __future__ import annotations

import importlib.util
import math
import pathlib
import sys

import numpy as np
import pytest

_REPO = pathlib.Path(__file__).resolve().parents[3]

for _pkg, _dir in (('hexapod_tools', 'src/hexapod_tools'), ('hexapod_control', 'src/hexapod_control')):
    if importlib.util.find_spec(_pkg) is None:
        sys.path.insert(0, str(_REPO / _dir))

_spec = importlib.util.spec_from_file_location('_hexapod_system_conftest', _REPO / 'tests' / 'conftest.py')
_system = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_system)
ros_domain_id = _system.ros_domain_id
ros_env = _system.ros_env
rclpy_context = _system.rclpy_context


def make_record(n: int = 1000, *, controller: str = 'ncfs', scenario: str = 'test',
                onset: float | None = 1.0, seed: int = 0, dt: float = 0.002):
    """A RunRecord with random but finite signals (fixed seed), t_s = k * dt."""
    from hexapod_tools.results import RunRecord

    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    pose_d = np.tile([0.0, 0.0, 1.6, 0.0, 0.0, 0.0], (n, 1)) + 0.01 * rng.standard_normal((n, 6))
    lo = np.array([0.1, -2.0, 0.0, 1.0])
    hi = np.array([5.0, 2.0, 3.0, 1.5])
    theta = lo + (hi - lo) * rng.uniform(size=(n, 6, 4))
    dist = np.zeros((n, 6))
    if onset is not None:
        dist[t >= onset] = 1000.0 * rng.standard_normal(6)
    return RunRecord(
        t_s=t, pose_desired=pose_d, pose_true=pose_d + 1e-3 * rng.standard_normal((n, 6)),
        stroke_desired_m=0.25 + 0.01 * rng.standard_normal((n, 6)),
        stroke_true_m=0.25 + 0.01 * rng.standard_normal((n, 6)),
        stroke_measured_m=0.25 + 0.01 * rng.standard_normal((n, 6)),
        valve_input=rng.uniform(-10, 10, (n, 6)), sliding_variable=rng.standard_normal((n, 6)),
        theta_hat=theta, load_force_n=5000 * rng.standard_normal((n, 6)), disturbance_n=dist,
        scenario=scenario, controller=controller, control_period_s=dt,
        disturbance_onset_s=onset, theta_min=lo, theta_max=hi)


@pytest.fixture
def record_factory():
    return make_record


def assert_metrics_close(a, b, path='metrics'):
    """Recursive comparison of metrics dicts, floats to a relative 1e-12."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            assert_metrics_close(a[k], b[k], f'{path}.{k}')
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_metrics_close(x, y, f'{path}[{i}]')
    elif isinstance(a, float) and not isinstance(b, str):
        assert b is not None and math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0), (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.fixture
def metrics_close():
    return assert_metrics_close
