"""The scalar hot path (hexapod_control._scalar) against the numpy formulation it repeats."""
import copy

import numpy as np
import pytest

from hexapod_control import _scalar
from hexapod_control.simulate import build_controller, load_scenario, run_scenario, validate_scenario

FIELDS = ("u", "e", "s", "theta_hat", "load_force_used_n", "saturated", "theta_at_bound")


def _scenario(name, law, estimators=None, gains=None, adapt_from_s=None, onset_s=None):
    sc = {k: copy.deepcopy(v) for k, v in load_scenario(name).items() if not k.startswith("_")}
    var = sc["controllers"][law]
    if estimators:
        var.setdefault("estimators", {}).update(estimators)
    sm = var.setdefault(law, {})
    sm.update(gains or {})
    if adapt_from_s is not None:
        sm.setdefault("adaptation", {})["start_time_s"] = adapt_from_s
    if onset_s is not None:
        sc["disturbance"]["onset_s"] = onset_s
    return validate_scenario(sc)


CASES = {
    # the paper's adaptation test early, with the disturbance: projection at the bounds, cavitation
    "paper_sim-adapting": ("paper_sim", {}, {}, 0.3, 0.6),
    # velocity from position only, and the bias state inside the velocity tracker
    "paper_sim-bias-in-tracker": ("paper_sim", {"acceleration_bias_estimation": True}, {}, None, 0.6),
    "paper_sim-plain-velocity-measured-lead": ("paper_sim", {"velocity_uses_acceleration": False},
                                               {"velocity_lead_source": "measured"}, 0.5, None),
    "paper_sim-partial-velocity-cancel": ("paper_sim", {}, {"measured_velocity_weight": 0.9}, None, 0.6),
    # realistic plant: a separate bias tracker, noise, quantisation, kappa < 1 (controllers_rig.yaml)
    "paper_circle": ("paper_circle", {}, {}, 0.4, None),
}


@pytest.mark.parametrize("law", ["ncfs", "ncfo"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_scalar_path_matches_numpy_reference(case, law, monkeypatch):
    """In a closed loop driven by the numpy controller, a second controller fed the same
    samples takes the scalar path at every step but the first and gives the same
    outputs, estimates and estimator states to round-off."""
    name, est, gains, adapt, onset = CASES[case]
    sc = _scenario(name, law, est, gains, adapt, onset)
    _, cfg = sc["_controller_configs"][law]
    ref_ctl = build_controller(law, cfg)
    ref_ctl.use_scalar_path = False
    fast = build_controller(law, cfg)
    calls = []
    real_step = _scalar.step
    monkeypatch.setattr(_scalar, "step", lambda *a: calls.append(1) or real_step(*a))
    worst = {f: 0.0 for f in FIELDS}
    seen = {"at_bound": False, "active": False}

    def hook(k, t, meas, sens, ref, out, plant):
        if k == 0:
            fast.reset(sens.stroke_m)
        o = fast.step(t, 0.002, sens, ref)
        for f in FIELDS:
            a, b = np.asarray(getattr(out, f), float), np.asarray(getattr(o, f), float)
            worst[f] = max(worst[f], float(np.max(np.abs(a - b) / (1.0 + np.abs(a)))))
        seen["at_bound"] |= bool(out.theta_at_bound.any())
        seen["active"] |= out.adaptation_active
        assert o.adaptation_active == out.adaptation_active and o.message == out.message

    rec, _ = run_scenario(sc, law, duration_s=1.2, hook=hook, controller_obj=ref_ctl)
    assert len(calls) == len(rec.t_s) - 1
    assert all(v < 1e-12 for v in worst.values()), worst
    for a, b in [(ref_ctl.velocity, fast.velocity), (ref_ctl.acceleration, fast.acceleration),
                 (ref_ctl.force_rate, fast.force_rate)]:
        for attr in ("position", "velocity", "bias", "value", "previous", "derivative"):
            if hasattr(a, attr):
                np.testing.assert_allclose(getattr(b, attr), getattr(a, attr), rtol=1e-12, atol=1e-12)
    if adapt is not None:
        assert seen["active"]
    if case == "paper_sim-adapting":
        assert seen["at_bound"], "the projection was not exercised"


def test_scalar_path_is_not_taken_with_ideal_overrides():
    """Ideal-sensing overrides and the first sample go through the numpy path."""
    from control_testutils import reference, sensors
    sc = load_scenario("paper_sim")
    _, cfg = sc["_controller_configs"]["ncfs"]
    ctl = build_controller("ncfs", cfg)
    ctl.reset(np.full(6, 0.25))
    s_plain = sensors(0.25, 1.2e6, 1.0e6, 2900.0)
    assert not _scalar.applicable(ctl, s_plain)      # filters initialise on their first sample
    ctl.step(0.0, 0.002, s_plain, reference(0.25))
    assert _scalar.applicable(ctl, s_plain)
    assert not _scalar.applicable(ctl, sensors(0.25, 1.2e6, 1.0e6, 2900.0, stroke_velocity_m_s=0.0))
    assert not _scalar.applicable(ctl, sensors(0.25, 1.2e6, 1.0e6, 2900.0, load_force_rate_n_s=0.0))
