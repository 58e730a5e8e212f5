"""The supervisor's switches on the simulated plant (paper profile): into a sliding-mode
law from warm standby without a bump, the blend of a cold hand-over bounded, the switch
into the PID exact, the re-entry after an outage rate-limited."""
import numpy as np
import pytest

from hexapod_control import ControllerConfig, LegSensors
from hexapod_control.mode_switch import Supervisor, build_controllers
from hexapod_testing import sine_leg_reference

DT = 0.002
#: Documented bound of the blend (mode_switch docstring): max |u_k - u_{k-1}| from the
#: switch to 10 steps after the blend <= BLEND_FACTOR x the largest step-to-step change
#: in the 0.2 s before it.  Measured on this scenario with the library's default gains
#: (paper values, placeholder PID): 6.6 (pid -> ncfs) and 7.8 (pid -> ncfo); an
#: unblended switch gives > 100.
BLEND_FACTOR = 10.0
CONFIG = __import__('pathlib').Path(__file__).resolve().parents[3] / 'config' / 'controllers.yaml'




@pytest.fixture(scope='module')
def cfg():
    """The library defaults, not controllers.yaml: the tuning changes those gains, the
    bound above was measured with these."""
    return ControllerConfig()


def _closed_loop(cfg, schedule, n, blend_s, first='pid', warm_standby=False):
    """Plant (paper profile) + supervisor; schedule {step: mode}; returns u (n, 6), names."""
    import hexapod_kinematics as hk
    from hexapod_plant import HexapodPlant, load_profile

    geom, inertia = hk.Geometry(), hk.PlatformInertia()
    plant = HexapodPlant(geom, inertia, load_profile('paper'), None, seed=0)
    plant.reset()
    sup = Supervisor(build_controllers(cfg, geom, inertia), first, DT, blend_s, warm_standby=warm_standby)
    us, names = [], []
    for k in range(n):
        if k in schedule:
            sup.request_mode(schedule[k])
        m = plant.measure()
        s = LegSensors(m.leg_length_m - geom.q0_m, m.cap_pressure_pa, m.rod_pressure_pa, m.load_force_n,
                       m.supply_pressure_pa)
        o = sup.step(k * DT, DT, s, sine_leg_reference(geom, k * DT))
        us.append(o.u)
        names.append(o.controller)
        plant.step(o.u, DT)
    return np.array(us), names


def switch_ratio(u, k0, blend_steps):
    """max |du| from the switch step to 10 steps after the blend / max |du| in 0.2 s before."""
    du = np.abs(np.diff(u, axis=0)).max(axis=1)   # du[j] = |u[j+1] - u[j]|
    before = du[k0 - 101:k0 - 1].max()
    around = du[k0 - 1:k0 + blend_steps + 10].max()
    return around / before


@pytest.mark.parametrize('target', ['ncfs', 'ncfo'])
def test_blend_into_sliding_mode_bounded(cfg, target):
    k0 = 600
    u, names = _closed_loop(cfg, {k0: target}, k0 + 60, 0.05)
    assert names[k0 - 1] == 'pid' and names[k0] == target
    ratio = switch_ratio(u, k0, 25)
    assert ratio <= BLEND_FACTOR, f'pid -> {target}: max |du| around the switch is {ratio:.1f} x the max before'
    # Without the blend the same switch jumps: the bound above is not vacuous.
    u0, _ = _closed_loop(cfg, {k0: target}, k0 + 5, 0.0)
    assert switch_ratio(u0, k0, 0) > 5 * BLEND_FACTOR


#: A switch from warm standby is bumpless: no step-to-step change around it beyond this
#: multiple of the largest in the 0.2 s before (the running motion's own steps).
WARM_FACTOR = 1.5


@pytest.mark.parametrize('target', ['ncfs', 'ncfo'])
def test_switch_from_warm_standby_into_sliding_mode_is_bumpless(target):
    """pid -> ncfs/ncfo with the tuned gains while tracking: with the inactive laws'
    estimators kept on the samples the switch changes u about as much as the running
    motion does (with or without the blend); restarted at the switch, the unblended
    switch jumps by far more."""
    from hexapod_control.params import load_controller_config

    cfg = load_controller_config(CONFIG)
    k0 = 2500          # 5 s: on the reference, after the start's re-entry path (3.8 s here)
    u, names = _closed_loop(cfg, {k0: target}, k0 + 60, 0.0, warm_standby=True)
    assert names[k0 - 1] == 'pid' and names[k0] == target
    warm = switch_ratio(u, k0, 0)
    blended = switch_ratio(_closed_loop(cfg, {k0: target}, k0 + 60, 0.05, warm_standby=True)[0], k0, 25)
    u0, _ = _closed_loop(cfg, {k0: target}, k0 + 60, 0.0, warm_standby=False)
    cold = switch_ratio(u0, k0, 0)
    print(f'pid -> {target}: max |du| around the switch {warm:.2f} x the running one warm '
          f'({blended:.2f} blended), {cold:.1f} x cold')
    assert warm <= WARM_FACTOR and blended <= WARM_FACTOR
    assert cold > 20 * WARM_FACTOR


def test_switch_into_pid_exact(cfg):
    k0, k1 = 600, 900
    u, names = _closed_loop(cfg, {k0: 'ncfs', k1: 'pid'}, k1 + 50, 0.05)
    assert names[k1] == 'pid'
    # the PID's first output is the last applied input, to rounding
    np.testing.assert_allclose(u[k1], u[k1 - 1], rtol=0, atol=1e-12)
    # afterwards the PID's own dynamics act on the state it was handed (not bounded here)


def _outage_run(cfg, reentry, law, k_out=500, n_out=250, n_after=1000):
    """Plant (paper profile) + supervisor tracking the sine; the valves safe (u = 0) for
    ``n_out`` steps from ``k_out`` while the reference goes on; returns the true stroke
    velocities (n, 6) m/s, the reference velocities and the step of the resume."""
    import hexapod_kinematics as hk
    from hexapod_plant import HexapodPlant, load_profile

    geom, inertia = hk.Geometry(), hk.PlatformInertia()
    plant = HexapodPlant(geom, inertia, load_profile('paper'), None, seed=0)
    plant.reset()
    sup = Supervisor(build_controllers(cfg, geom, inertia), law, DT, 0.05, reentry=reentry)
    v, vref = [], []
    for k in range(k_out + n_out + n_after):
        m = plant.measure()
        s = LegSensors(m.leg_length_m - geom.q0_m, m.cap_pressure_pa, m.rod_pressure_pa, m.load_force_n,
                       m.supply_pressure_pa)
        ref = sine_leg_reference(geom, k * DT)
        o = sup.safe('watchdog: test') if k_out <= k < k_out + n_out else sup.step(k * DT, DT, s, ref)
        plant.step(o.u, DT)
        v.append(plant.truth().stroke_velocity_m_s)
        vref.append(ref.velocity_m_s)
    return np.array(v), np.array(vref), k_out + n_out


@pytest.mark.parametrize('law', ['pid', 'ncfs'])
def test_resume_after_an_outage_rejoins_along_the_rate_limited_path(law):
    """After 0.5 s of safe state the legs lag the reference by centimetres; the law rejoins
    it along the re-entry path: no leg faster than the reference's own speed plus the
    path's limit (+10 % for the tracking error), where resuming onto the reference at
    once is more than 1.5 times as fast. (The path allows up to SPEED_OVERSHOOT times the
    reference's speed, for a reference that keeps one speed through the whole path; the
    sine here turns within it.)"""
    from hexapod_control.params import load_controller_config
    from hexapod_control.reentry import ReentryLimits

    cfg = load_controller_config(CONFIG)
    limits = ReentryLimits()
    v, vref, k1 = _outage_run(cfg, limits, law)
    bound = np.abs(vref[k1:]).max() + 1.1 * limits.max_leg_velocity_m_s
    fast = np.abs(v[k1:]).max()
    v0, _, _ = _outage_run(cfg, None, law)
    jump = np.abs(v0[k1:]).max()
    print(f'{law}: after the outage max |x_L\'| {1e3 * fast:.1f} mm/s with the path (bound {1e3 * bound:.1f}), '
          f'{1e3 * jump:.1f} mm/s without')
    assert fast <= bound
    assert jump > 1.5 * bound
