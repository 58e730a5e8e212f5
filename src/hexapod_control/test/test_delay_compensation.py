"""Delay compensation: the sliding-mode laws predict over a known sample-to-command delay.

A realtime loop applies the command of sample t_k from t_k + d (transport and compute),
so the ZOH mid-point the cancelled theta1 phi1 x2 is evaluated at moves by d.
"""
import math
import pathlib
import sys

import numpy as np
import pytest

from hexapod_control.loop_timing import CommandDelayEstimator
from hexapod_control.mode_switch import Supervisor, build_controller, build_controllers
from hexapod_control.params import load_controller_config
from hexapod_control.scenario import controller_configs
from hexapod_kinematics.config import config_dir
from hexapod_kinematics.scenario import load_scenario, parse_scenario

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from control_testutils import reference, sensors  # noqa: E402


def _variant(law, **gains):
    sc = load_scenario("paper_sim_nominal").to_dict()
    sc["controllers"][law].setdefault(law, {}).update(gains)
    sc = parse_scenario(sc)
    return sc, controller_configs(sc)[law][1]


def _drive(ctl, n=40):
    """A fixed, moving sample sequence (seeded) through ``ctl``; the outputs' u."""
    rng = np.random.default_rng(3)
    ctl.reset(np.full(6, 0.25))
    us = []
    for k in range(n):
        t = 0.002 * k
        x = 0.25 + 0.01 * np.sin(2.0 * t) + 1e-5 * rng.standard_normal(6)
        sens = sensors(x, 1.2e6 + 1e3 * k, 0.9e6, 2e3)
        ref = reference(0.25 + 0.01 * np.sin(2.0 * t), 0.02 * np.cos(2.0 * t), -0.04 * np.sin(2.0 * t) + 0.3, 0.0)
        us.append(ctl.step(t, 0.002, sens, ref).u)
    return np.array(us)


@pytest.mark.parametrize("law", ["ncfs", "ncfo"])
def test_a_known_delay_adds_to_the_lead(law):
    """set_command_delay(d) with velocity_lead_s = T is the law with velocity_lead_s = T + d;
    and it changes the output."""
    _, cfg = _variant(law, velocity_lead_s=1e-3)
    _, cfg_sum = _variant(law, velocity_lead_s=1.65e-3)
    a, b, plain = build_controller(law, cfg), build_controller(law, cfg_sum), build_controller(law, cfg)
    a.set_command_delay(0.65e-3)
    a.reset(np.full(6, 0.25))                    # the delay describes the loop: kept by reset
    ua, ub, up = _drive(a), _drive(b), _drive(plain)
    np.testing.assert_allclose(ua, ub, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(ua - up)) > 1e-3


@pytest.mark.parametrize("bad", [-1e-4, 1.5, math.nan, math.inf, "x"])
def test_invalid_delays_are_refused_by_name(bad):
    _, cfg = _variant("ncfs")
    ctl = build_controller("ncfs", cfg)
    with pytest.raises(ValueError, match="command_delay_s"):
        ctl.set_command_delay(bad)
    assert ctl.command_delay_s == 0.0


def test_supervisor_sets_the_delay_on_the_sliding_mode_laws_only():
    cfg = load_controller_config(config_dir() / "controllers.yaml")
    sup = Supervisor(build_controllers(cfg), "ncfs", 0.002, 0.05)
    sup.set_command_delay(4e-4)
    assert sup.controllers["ncfs"].command_delay_s == 4e-4 and sup.controllers["ncfo"].command_delay_s == 4e-4
    assert not hasattr(sup.controllers["pid"], "command_delay_s")
    with pytest.raises(ValueError, match="command_delay_s"):
        sup.set_command_delay(math.nan)
    assert sup.controllers["ncfs"].command_delay_s == 4e-4


# --- the estimator ------------------------------------------------------------------
def test_estimator_is_the_median_publish_plus_median_receive_per_block():
    est = CommandDelayEstimator(0.002, window=5)
    rng = np.random.default_rng(0)
    rx = 1e-4 + 2e-5 * rng.random(5)
    pub = rx + 3e-4 + 2e-5 * rng.random(5)
    updates = [est.add(r, p) for r, p in zip(rx, pub)]
    assert updates == [False] * 4 + [True]
    assert est.estimate_s == pytest.approx(np.median(pub) + np.median(rx), rel=1e-12)
    assert (est.inbound_s, est.sample_to_publish_s) == (np.median(rx), np.median(pub))
    first = est.estimate_s
    for _ in range(4):                        # the next block is not complete: unchanged
        assert not est.add(2e-4, 9e-4)
    assert est.estimate_s == first
    assert est.add(2e-4, 9e-4) and est.estimate_s == pytest.approx(1.1e-3)


@pytest.mark.parametrize("rx, pub", [(-1e-5, 3e-4), (2e-4, 1e-4), (1e-4, 0.002), (math.nan, 3e-4),
                                     (1e-4, math.inf)])
def test_estimator_drops_samples_from_unsynchronised_clocks(rx, pub):
    est = CommandDelayEstimator(0.002, window=1)
    assert not est.add(rx, pub)
    assert est.rejected == 1 and est.estimate_s == 0.0
    assert est.add(1e-4, 4e-4) and est.estimate_s == pytest.approx(5e-4)


def test_estimator_clamps_below_the_period_and_resets():
    est = CommandDelayEstimator(0.002, window=1)
    assert est.add(1.5e-3, 1.9e-3)          # 3.4 ms: the command lands in the next period
    assert est.estimate_s == pytest.approx(0.999 * 0.002)
    est.reset()
    assert est.estimate_s == 0.0 and math.isnan(est.inbound_s)


@pytest.mark.parametrize("n_measured, source", [(4, "plant"), (3, "plant"), (2, "own clock"), (0, "own clock")])
def test_estimator_prefers_the_consumers_measured_delay(n_measured, source):
    """A block with at least half its samples carrying the plant's measured offset takes
    their median; otherwise the own-clock estimate (median publish + median receive)."""
    est = CommandDelayEstimator(0.002, window=6)
    measured = [6.5e-4, 6.6e-4, 6.4e-4, 6.7e-4][:n_measured]
    offsets = measured + [-1.0] * (6 - n_measured)      # -1: "not measured"
    for off in offsets[:-1]:
        assert not est.add(2e-4, 5e-4, off)
    assert est.add(2e-4, 5e-4, offsets[-1])
    assert est.source == source
    if source == "plant":
        assert est.estimate_s == pytest.approx(np.median(measured), rel=1e-12)
        assert est.measured_s == est.estimate_s
    else:
        assert est.estimate_s == pytest.approx(7e-4)       # own clock: 5e-4 + 2e-4
    est.reset()
    assert est.source == "" and math.isnan(est.measured_s)


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.002, 0.01, -1e-9])
def test_estimator_ignores_measured_offsets_outside_the_period(bad):
    est = CommandDelayEstimator(0.002, window=2)
    est.add(2e-4, 5e-4, bad)
    assert est.add(2e-4, 5e-4, bad)
    assert est.source == "own clock" and math.isnan(est.measured_s)


@pytest.mark.parametrize("kw", [dict(period_s=0.0), dict(period_s=math.nan), dict(period_s=0.002, window=0),
                                dict(period_s=0.002, window=2.5)])
def test_estimator_refuses_bad_construction(kw):
    with pytest.raises(ValueError):
        CommandDelayEstimator(**kw)
