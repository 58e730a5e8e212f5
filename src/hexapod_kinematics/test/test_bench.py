"""Smoke test of the benchmark (timings are not asserted: machine dependent)."""

import json

from hexapod_kinematics import bench


def test_bench_runs_and_prints_one_json_line(capsys):
    assert bench.main(["--n", "60", "--seed", "3", "--traj-s", "0.5"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    result = json.loads(out[0])
    for key in ("fk_median_us", "fk_p99_us", "fk_mean_iterations", "scipy_median_us",
                "scipy_p99_us", "speedup_median", "target", "target_met"):
        assert key in result
    assert result["fk_failures"] == 0
    assert result["scipy_failures_or_off_by_1e-9"] == 0
    assert result["fk_max_pose_error"] <= 1e-9
    assert result["paper_sim_500hz"]["fk_failures_or_off_by_1e-9"] == 0
    assert isinstance(result["target_met"], bool)
    assert result["n_solves"] == 60 and result["paper_sim_500hz"]["n_solves"] == 250
    # The stateful solver is reported on the same trajectory against the same scipy
    # run, and the scipy settings are stated.
    st = result["paper_sim_500hz"]["stateful_solver"]
    assert st["fk_failures_or_off_by_1e-9"] == 0
    assert isinstance(st["target_met"], bool) and isinstance(result["paper_sim_500hz"]["target_met"], bool)
    assert st["scipy_median_us"] == result["paper_sim_500hz"]["scipy_median_us"]
    assert "hybr" in result["scipy_settings"]["call"] and "analytic" in result["scipy_settings"]["jac"]
