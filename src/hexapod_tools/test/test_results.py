"""RunRecord validation, metrics against closed forms, npz round trip."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hexapod_tools.results import RunRecord, compute_metrics, load_npz, save_npz

DT = 0.002
N = 5000                     # 10 s
ONSET = 5.0                  # 2500 steps before, 2500 after
A_BEFORE = np.array([1e-3, 2e-3, 3e-3, 1e-3, 2e-3, 5e-4])   # m, m, m, rad, rad, rad
A_AFTER = np.array([4e-3, 1e-3, 2e-3, 3e-3, 1e-4, 2e-3])
KEYS = ('x_m', 'y_m', 'z_m', 'roll_deg', 'pitch_deg', 'yaw_deg')
DEG = np.array([1, 1, 1, 180 / math.pi, 180 / math.pi, 180 / math.pi])


def sine_record(onset=ONSET, leg_err=7e-4):
    """Error = A sin(2 pi t) with amplitude A_BEFORE before the onset, A_AFTER after.

    1 Hz sampled at 500 Hz: both halves hold 5 whole periods, the peaks (t = 0.25 + k)
    are samples, so max |e| = A and rms = A / sqrt(2) exactly (up to rounding).
    """
    t = np.arange(N) * DT
    amp = np.where((t < ONSET)[:, None], A_BEFORE, A_AFTER)
    err = amp * np.sin(2 * np.pi * t)[:, None]
    pose_d = np.tile([0.1, -0.1, 1.6, 0.01, -0.02, 0.03], (N, 1))
    stroke_d = np.full((N, 6), 0.25)
    stroke_t = stroke_d.copy()
    stroke_t[1234, 3] += leg_err
    stroke_t[10, 0] -= leg_err / 2
    z = np.zeros((N, 6))
    return RunRecord(
        t_s=t, pose_desired=pose_d, pose_true=pose_d + err, stroke_desired_m=stroke_d,
        stroke_true_m=stroke_t, stroke_measured_m=stroke_t, valve_input=z, sliding_variable=z,
        theta_hat=np.ones((N, 6, 4)) * 0.5, load_force_n=z, disturbance_n=z, scenario='sine',
        controller='ncfs', control_period_s=DT, disturbance_onset_s=onset,
        theta_min=np.zeros(4), theta_max=np.ones(4))


def test_metrics_sine_closed_form():
    rec = sine_record()
    m = compute_metrics(rec, wall_time_s=2.5)
    assert set(m) == {'scenario', 'controller', 'duration_s', 'control_period_s', 'pose_error',
                      'leg_error_max_m', 'theta_final', 'theta_fraction_on_bound',
                      'wall_time_s', 'real_time_factor'}
    assert m['duration_s'] == pytest.approx(10.0, abs=1e-12)
    assert m['control_period_s'] == DT
    assert m['real_time_factor'] == pytest.approx(4.0, abs=1e-12)
    assert m['wall_time_s'] == 2.5
    assert m['leg_error_max_m'] == pytest.approx(7e-4, abs=1e-15)
    for i, key in enumerate(KEYS):
        e = m['pose_error'][key]
        ab, aa = A_BEFORE[i] * DEG[i], A_AFTER[i] * DEG[i]
        assert e['before']['max_abs'] == pytest.approx(ab, rel=1e-9), key
        assert e['after']['max_abs'] == pytest.approx(aa, rel=1e-9), key
        assert e['before']['rms'] == pytest.approx(ab / math.sqrt(2), rel=1e-9), key
        assert e['after']['rms'] == pytest.approx(aa / math.sqrt(2), rel=1e-9), key
        assert e['max_abs'] == pytest.approx(max(ab, aa), rel=1e-9), key
        assert e['rms'] == pytest.approx(math.sqrt((ab ** 2 + aa ** 2) / 4), rel=1e-9), key


def test_metrics_without_disturbance():
    rec = sine_record(onset=None)
    m = compute_metrics(rec, wall_time_s=1.0)
    for key in KEYS:
        e = m['pose_error'][key]
        assert e['after'] is None
        assert e['before'] == {'max_abs': e['max_abs'], 'rms': e['rms']}


def test_onset_after_end_and_before_start():
    m = compute_metrics(sine_record(onset=100.0), 1.0)
    assert m['pose_error']['x_m']['after'] is None
    m = compute_metrics(sine_record(onset=-1.0), 1.0)
    assert m['pose_error']['x_m']['before'] is None
    assert m['pose_error']['x_m']['after']['max_abs'] == m['pose_error']['x_m']['max_abs']


def test_angle_error_wraps():
    rec = sine_record(onset=None)
    pd = np.array(rec.pose_desired)
    pt = np.array(rec.pose_true)
    pd[:, 5] = math.pi - 1e-3
    pt[:, 5] = -math.pi + 1e-3       # true - desired = 2e-3 rad after wrapping
    rec2 = dataclasses.replace(rec, pose_desired=pd, pose_true=pt)
    m = compute_metrics(rec2, 1.0)
    assert m['pose_error']['yaw_deg']['max_abs'] == pytest.approx(math.degrees(2e-3), rel=1e-6)


def test_fraction_on_bound():
    rng = np.random.default_rng(3)
    rec = sine_record()
    lo = np.array([0.0, -1.0, 2.0, 10.0])
    hi = np.array([1.0, 1.0, 4.0, 20.0])
    theta = lo + (hi - lo) * rng.uniform(0.1, 0.9, size=(N, 6, 4))
    expected = np.zeros((6, 4))
    for leg in range(6):
        for j in range(4):
            k = (leg * 4 + j) * 100           # steps on a bound
            theta[:k // 2, leg, j] = lo[j]
            theta[k // 2:k, leg, j] = hi[j] * (1 - 1e-9)   # within rtol 1e-6 of the range
            expected[leg, j] = k / N
    theta[N - 1, 2, 1] = hi[1] * (1 - 1e-3)   # not on the bound (outside tolerance)
    rec2 = dataclasses.replace(rec, theta_hat=theta, theta_min=lo, theta_max=hi)
    m = compute_metrics(rec2, 1.0)
    np.testing.assert_allclose(m['theta_fraction_on_bound'], expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(m['theta_final'], theta[-1])


def test_nan_refused():
    rec = sine_record()
    bad = np.array(rec.pose_true)
    bad[17, 2] = np.nan
    with pytest.raises(ValueError, match='pose_true'):
        dataclasses.replace(rec, pose_true=bad)
    bad_th = np.array(rec.theta_hat)
    bad_th[3, 1, 2] = np.inf
    with pytest.raises(ValueError, match='theta_hat'):
        dataclasses.replace(rec, theta_hat=bad_th)
    # arrays smuggled in after construction are caught by compute_metrics
    object.__setattr__(rec, 'valve_input', np.full((N, 6), np.nan))
    with pytest.raises(ValueError, match='valve_input'):
        compute_metrics(rec, 1.0)


@pytest.mark.parametrize('field,value,match', [
    ('pose_true', np.zeros((N, 5)), 'pose_true must have shape'),
    ('theta_hat', np.zeros((N, 6, 3)), 'theta_hat must have shape'),
    ('t_s', np.arange(N)[::-1] * DT, 'strictly increasing'),
    ('theta_min', np.full(4, 2.0), 'theta_min must be <= theta_max'),
    ('control_period_s', 0.0, 'control_period_s'),
    ('disturbance_onset_s', float('nan'), 'disturbance_onset_s'),
])
def test_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(sine_record(), **{field: value})


def test_record_is_read_only():
    rec = sine_record()
    with pytest.raises(ValueError):
        rec.pose_true[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        rec.controller = 'pid'


def test_bad_wall_time():
    for w in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='wall_time_s'):
            compute_metrics(sine_record(), w)


@pytest.mark.parametrize('onset', [ONSET, None])
def test_npz_round_trip(tmp_path, record_factory, onset):
    rec = record_factory(n=300, onset=onset, seed=5)
    save_npz(rec, tmp_path / 'r.npz')
    back = load_npz(tmp_path / 'r.npz')
    for f in dataclasses.fields(RunRecord):
        a, b = getattr(rec, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        else:
            assert a == b, f.name
    assert compute_metrics(rec, 1.0) == compute_metrics(back, 1.0)


def test_onset_sample_belongs_to_after():
    """The step at t == onset counts as 'after' (before is t < onset)."""
    rec = sine_record(onset=None)
    pt = np.array(rec.pose_desired)
    k = 2000
    pt[k, 0] += 1e-3
    rec2 = dataclasses.replace(rec, pose_true=pt, disturbance_onset_s=float(rec.t_s[k]))
    e = compute_metrics(rec2, 1.0)['pose_error']['x_m']
    assert e['before'] == {'max_abs': 0.0, 'rms': 0.0}
    assert e['after']['max_abs'] == pytest.approx(1e-3, rel=1e-12)
    assert e['after']['rms'] == pytest.approx(1e-3 / math.sqrt(N - k), rel=1e-12)
