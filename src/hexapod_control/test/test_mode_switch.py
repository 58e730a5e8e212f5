"""Supervisor (ROS-free): start = library, bumpless switches, blend, safe state, gains."""
import dataclasses
import math
import pathlib

import numpy as np
import pytest

from hexapod_control import (ControllerConfig, LegReference, LegSensors, NCFSController, PIDController,
                             load_controller_config)
from hexapod_control.mode_switch import ReferenceBuffer, Supervisor, build_controllers

CONFIG = pathlib.Path(__file__).resolve().parents[3] / 'config' / 'controllers.yaml'
DT = 0.002


@pytest.fixture(scope='module')
def cfg():
    """The library defaults, not controllers.yaml (which the tuning changes)."""
    return ControllerConfig()


@pytest.fixture(scope='module')
def file_cfg():
    return load_controller_config(CONFIG)


def test_start_reproduces_library(file_cfg):
    cfg = file_cfg
    rng = np.random.default_rng(3)
    sup = Supervisor(build_controllers(cfg), 'ncfs', DT, 0.05, reentry=None)   # the library has no path
    lib = NCFSController(cfg.ncfs, cfg.hydraulics, cfg.estimators)
    for k in range(50):
        s = LegSensors(0.25 + 1e-3 * rng.normal(size=6), 1e6 + 1e4 * rng.normal(size=6),
                       8e5 + 1e4 * rng.normal(size=6), 2e3 + 50 * rng.normal(size=6), 2e6)
        r = LegReference(0.25 + 1e-3 * rng.normal(size=6), 0.01 * rng.normal(size=6), rng.normal(size=6),
                         10 * rng.normal(size=6))
        if k == 0:
            lib.reset(s.stroke_m)
        o = sup.step(k * DT, DT, s, r)
        np.testing.assert_array_equal(o.u, lib.step(k * DT, DT, s, r).u)
        assert o.controller == 'ncfs' and not o.safe_state


def test_safe_state_then_resume_without_kick(cfg):
    sup = Supervisor(build_controllers(cfg), 'pid', DT, 0.05, reentry=None)   # the 10 mm gap: no path
    s = LegSensors(np.full(6, 0.25), np.full(6, 1e6), np.full(6, 8e5), np.full(6, 2e3), 2e6)
    r = LegReference.hold(np.full(6, 0.26))       # 10 mm error: PID output 4 V
    for k in range(20):
        o = sup.step(k * DT, DT, s, r)
    assert np.all(np.abs(o.u) > 1.0)
    bad = LegSensors(np.array([math.nan, .25, .25, .25, .25, .25]), s.cap_pressure_pa, s.rod_pressure_pa,
                     s.load_force_n, 2e6)
    o = sup.step(20 * DT, DT, bad, r)
    assert o.safe_state and o.rejected and o.controller == 'safe' and 'non-finite' in o.reason
    np.testing.assert_array_equal(o.u, np.zeros(6))
    o = sup.safe('watchdog: test')
    assert o.safe_state and not o.rejected
    o = sup.step(22 * DT, DT, s, r)             # resume: PID re-initialised from u = 0
    assert o.controller == 'pid' and not o.safe_state
    np.testing.assert_allclose(o.u, 0.0, atol=1e-12)
    # into a sliding-mode law the resume is blended from 0: |u| <= u_max / N on the first step
    sup.request_mode('ncfs')
    sup.safe('watchdog: test')
    o = sup.step(23 * DT, DT, s, r)
    assert o.controller == 'ncfs' and o.blend_weight == pytest.approx(1 / 25)
    assert np.all(np.abs(o.u) <= cfg.ncfs.u_max_v / 25 + 1e-12)


def test_safe_before_start_and_invalid_requests(cfg):
    sup = Supervisor(build_controllers(cfg), 'ncfo', DT, 0.05)
    o = sup.safe('waiting')
    assert o.controller == 'safe' and o.mode == 'ncfo' and not sup.started
    with pytest.raises(ValueError, match='ncfs, ncfo, pid'):
        sup.request_mode('lqr')
    with pytest.raises(ValueError):
        sup.update_params('pid', cfg.ncfs)
    with pytest.raises(ValueError):
        Supervisor(build_controllers(cfg), 'x', DT, 0.05)
    with pytest.raises(ValueError):
        sup.set_blend(-1.0)


@pytest.mark.parametrize('mode', ['ncfs', 'ncfo', 'pid'])
def test_each_sample_is_checked_once_and_a_bad_one_still_refused(cfg, mode, monkeypatch):
    """The supervisor checks a sample and steps the controller's step_checked (the
    controller's own step would check it again); a NaN sample is still refused."""
    import hexapod_control.interface as interface
    import hexapod_control.mode_switch as ms

    calls = []
    real = interface.check_inputs

    def counting(*a):
        calls.append(1)
        return real(*a)
    monkeypatch.setattr(ms, 'check_inputs', counting)
    controllers = build_controllers(cfg)
    for c in controllers.values():     # the checking step is never the one called
        c.step = None
    sup = Supervisor(controllers, mode, DT, 0.05)
    sens = LegSensors(np.full(6, 0.25), np.full(6, 1.2e6), np.full(6, 1e6), np.full(6, 500.0), 2e6)
    for k in range(3):
        out = sup.step(k * DT, DT, sens, LegReference.hold(np.full(6, 0.25)))
        assert not out.safe_state
    assert len(calls) == 3
    bad = dataclasses.replace(sens, cap_pressure_pa=np.full(6, math.nan))
    out = sup.step(3 * DT, DT, bad, LegReference.hold(np.full(6, 0.25)))
    assert out.safe_state and 'non-finite' in out.reason


def test_gain_updates_between_steps(cfg):
    s = LegSensors(np.full(6, 0.25), np.full(6, 1e6), np.full(6, 8e5), np.full(6, 2e3), 2e6)
    r = LegReference.hold(np.full(6, 0.251))
    sup = Supervisor(build_controllers(cfg), 'pid', DT, 0.05, reentry=None)
    for k in range(10):
        o = sup.step(k * DT, DT, s, r)
    sup.update_params('pid', dataclasses.replace(cfg.pid, kp_v_per_m=4 * cfg.pid.kp_v_per_m))
    assert sup.controllers['pid'].params.kp_v_per_m == cfg.pid.kp_v_per_m   # not before the step
    o2 = sup.step(10 * DT, DT, s, r)
    assert sup.controllers['pid'].params.kp_v_per_m == 4 * cfg.pid.kp_v_per_m
    assert isinstance(sup.controllers['pid'], PIDController)
    np.testing.assert_allclose(o2.u, o.u, atol=1e-12)     # bumpless gain change
    new = dataclasses.replace(cfg.ncfs, lambda_1_s=35.0)
    sup.update_params('ncfs', new)
    sup.step(11 * DT, DT, s, r)
    assert sup.controllers['ncfs'].params.lambda_1_s == 35.0


def test_reference_buffer():
    b = ReferenceBuffer(max_size=3)
    for k in (5, 6, 7):
        b.put(k, f'r{k}')
    assert b.pop(4) is None and b.newer_than(4)
    assert b.pop(6) == 'r6' and len(b) == 1       # 5 dropped as older
    assert not b.newer_than(7) and b.pop(7) == 'r7'
    for k in range(10):
        b.put(k, k)
    assert len(b) == 3 and b.dropped == 7


@pytest.mark.parametrize('law', ['ncfs', 'ncfo'])
def test_warm_standby_reproduces_the_law_that_ran_all_along(cfg, law):
    """A law shadowed on every sample and then taken over gives, to the bit, the output of
    the same law stepped all along (adaptation off: theta_hat is the only state a shadow
    leaves alone); a shadow changes neither theta_hat nor the adaptation's switch-on."""
    rng = np.random.default_rng(5)
    samples = []
    for k in range(40):
        x = 0.25 + 0.002 * np.sin(0.3 * k) + 1e-4 * rng.normal(size=6)
        samples.append((LegSensors(x, 1e6 + 1e4 * rng.normal(size=6), 8e5 + 1e4 * rng.normal(size=6),
                                   2e3 + 50 * rng.normal(size=6), 2e6),
                        LegReference(0.25 + 0.002 * np.sin(0.3 * k + 0.1) * np.ones(6), np.full(6, 0.001),
                                     np.zeros(6), np.zeros(6))))
    off = dataclasses.replace(getattr(cfg, law), adaptation=dataclasses.replace(
        getattr(cfg, law).adaptation, enabled=False))
    on = dataclasses.replace(getattr(cfg, law), adaptation=dataclasses.replace(
        getattr(cfg, law).adaptation, enabled=True, start_time_s=0.0))
    for params, check in ((off, 'output'), (on, 'theta')):
        c = dataclasses.replace(cfg, **{law: params})
        running, standby = build_controllers(c)[law], build_controllers(c)[law]
        for ctl in (running, standby):
            ctl.reset(samples[0][0].stroke_m)
        theta0 = standby.theta_hat.copy()
        for k, (s, r) in enumerate(samples[:-1]):
            u = running.step(k * DT, DT, s, r).u
            standby.shadow(k * DT, DT, s, r)
        if check == 'theta':
            np.testing.assert_array_equal(standby.theta_hat, theta0)
            assert not np.array_equal(running.theta_hat, theta0)       # the running law adapted
            continue
        standby.take_over(u)
        k = len(samples) - 1
        np.testing.assert_array_equal(standby.step(k * DT, DT, *samples[-1]).u,
                                      running.step(k * DT, DT, *samples[-1]).u)
