"""The adaptation entry of metrics.json, the ratio figure, and paper_sim_adaptive."""
from __future__ import annotations

import json

import numpy as np
import pytest

from hexapod_control.scenario import controller_configs
from hexapod_kinematics.config import read_yaml
from hexapod_kinematics.scenario import find_scenario, parse_scenario
from hexapod_tools.figures import RATIO_FIGURE, write_ratio_figure
from hexapod_tools.results import adaptation_metrics
from hexapod_tools.simulate import adaptation_summary, load_scenario, main, run_scenario

TRUE = np.array([3.45e7, 0.0, 0.05, 2.45])
HAT0 = np.array([3.0e7, 0.0, 0.05, 3.0])


def _with_theta(record_factory, n=1000, start_k=500):
    """A record whose estimates are TRUE before ``start_k`` and go linearly from HAT0 to
    the midpoint of HAT0 and TRUE at the end; leg 2's error 3 mm at step 700, 1 mm at 100."""
    import dataclasses
    rec = record_factory(n=n, onset=None, seed=4)
    th = np.tile(TRUE, (n, 6, 1))
    w = np.linspace(0.0, 0.5, n - start_k)[:, None, None]
    th[start_k:] = HAT0 + w * (TRUE - HAT0)
    stroke = np.full((n, 6), 0.25)
    true = stroke.copy()
    true[700, 2] += 3e-3
    true[100, 2] += 1e-3
    return dataclasses.replace(rec, theta_hat=th, stroke_desired_m=stroke, stroke_true_m=true,
                               theta_min=np.zeros(4), theta_max=np.array([5e7, 0.2, 0.07, 3.5]))


def test_adaptation_metrics_against_closed_forms(record_factory):
    rec = _with_theta(record_factory)
    start = rec.t_s[500]
    m = adaptation_metrics(rec, start_s=start, theta_hat0=HAT0, theta_true=TRUE, enabled=True, settle_s=0.2)
    r_true = TRUE[:3] / TRUE[3]
    r0 = HAT0[:3] / HAT0[3]
    th_end = HAT0 + 0.5 * (TRUE - HAT0)
    r_end = th_end[:3] / th_end[3]
    assert m["ratio_true"] == pytest.approx(r_true.tolist())
    assert m["ratio_distance_at_start"] == pytest.approx(np.abs(r0 - r_true).tolist())
    assert m["ratio_distance_at_end"] == pytest.approx(np.abs(r_end - r_true).tolist())
    q = np.abs(r_end - r_true)[[0, 2]] / np.abs(r0 - r_true)[[0, 2]]
    assert m["ratio_distance_end_over_start"][0] == pytest.approx(q[0])
    assert m["ratio_distance_end_over_start"][2] == pytest.approx(q[1])
    assert m["ratio_distance_end_over_start"][1] is None           # theta2 = 0 both: no start distance
    assert 0.4 < q[0] < 0.6                                        # halfway in theta, not in the ratio
    assert m["leg_error_max_after_start_m"] == pytest.approx(3e-3)  # the 1 mm at step 100 is before
    assert m["leg_error_max_settled_m"] == pytest.approx(3e-3)      # step 700 (1.4 s) >= 1.0 + 0.2 s
    json.dumps(m)


def test_settled_window_leaves_out_the_first_settle_s(record_factory):
    rec = _with_theta(record_factory)
    m = adaptation_metrics(rec, start_s=rec.t_s[500], theta_hat0=HAT0, theta_true=TRUE, enabled=True,
                           settle_s=rec.t_s[300] + 1e-9)             # window from step 801: after the 3 mm
    assert m["leg_error_max_settled_m"] == pytest.approx(0.0, abs=1e-15)
    m = adaptation_metrics(rec, start_s=rec.t_s[500], theta_hat0=HAT0, theta_true=TRUE, enabled=True,
                           settle_s=100.0)
    assert m["leg_error_max_settled_m"] is None


def test_ratio_figure(tmp_path, record_factory):
    rec = _with_theta(record_factory)
    p = write_ratio_figure(rec, TRUE, tmp_path, start_s=1.0)
    assert p.name == RATIO_FIGURE and p.read_bytes()[:4] == b"\x89PNG" and p.stat().st_size > 5000


def test_paper_sim_adaptive_parses_with_its_design():
    sc = load_scenario("paper_sim_adaptive")
    cfgs = controller_configs(sc)
    assert set(cfgs) >= {"ncfs", "ncfs_nominal"}
    law, cfg = cfgs["ncfs"]
    ad = cfg.ncfs.adaptation
    assert law == "ncfs" and ad.enabled and ad.start_time_s == 40.0
    assert ad.theta_hat0.tolist() == HAT0.tolist()
    assert ad.adapted.tolist() == [True, False, False, True]
    assert cfg.ncfs.switching_gain_m_s3 / cfg.ncfs.boundary_layer_m_s2 == pytest.approx(1250.0 / 3.5, rel=1e-3)
    nominal = cfgs["ncfs_nominal"][1].ncfs
    assert not nominal.adaptation.enabled and nominal.adaptation.theta_hat0.tolist() == TRUE.tolist()
    assert nominal.switching_gain_m_s3 == cfg.ncfs.switching_gain_m_s3


def _early_adaptive(start_s):
    """paper_sim_adaptive with the switch-on moved to ``start_s``."""
    path = find_scenario("paper_sim_adaptive")
    data = read_yaml(path)
    data["controllers"]["ncfs"]["ncfs"]["adaptation"]["start_time_s"] = start_s
    return parse_scenario(data, path)


def test_a_short_adaptive_run_reports_the_ratios_it_reached():
    """0.5 s after an early switch-on: the metrics' distances are those of the record's
    last estimates, and the adapted ratio theta1/theta4 has moved off theta_hat0."""
    sc = _early_adaptive(1.0)
    rec, _ = run_scenario(sc, "ncfs", 1.5)
    m = adaptation_summary(sc, "ncfs", rec)
    assert m["theta_true"] == pytest.approx(TRUE.tolist())
    r_end = rec.theta_hat[-1, :, 0] / rec.theta_hat[-1, :, 3]
    assert m["ratio_distance_at_end"][0] == pytest.approx(np.max(np.abs(r_end - TRUE[0] / TRUE[3])))
    assert np.all(np.abs(r_end - HAT0[0] / HAT0[3]) > 1e4)         # it moved
    np.testing.assert_array_equal(rec.theta_hat[-1, :, 1:3], np.tile(HAT0[1:3], (6, 1)))   # fixed


def test_cli_writes_the_adaptation_entry_and_the_ratio_figure(tmp_path):
    out = tmp_path / "o"
    assert main(["paper_sim_adaptive", "--controller", "ncfs", "--duration", "0.1", "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["adaptation"]["start_s"] == 40.0 and m["adaptation"]["leg_error_max_after_start_m"] is None
    assert (out / RATIO_FIGURE).exists()
