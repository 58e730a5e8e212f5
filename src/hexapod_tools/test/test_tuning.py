"""Tuning studies: the ``tune:`` section's parser (every error names the file and the key,
before any run), the objective against a hand-computed table, and a tiny tuning study on
a real Dask LocalCluster of 2 worker processes (the proposed gains file, the comparison
with the config's gains on the same plants, config/ unchanged, --resume runs nothing)."""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import sqlite3

import pytest
import yaml

from hexapod_tools.study import StudyError, load_study

REPO = pathlib.Path(__file__).resolve().parents[3]
TUNE_PID = REPO / "config" / "studies" / "tune_pid.yaml"

#: 1 s of paper_sim_nominal on 2 plants, 2 gains: 5 members x 2 generations + the config's.
TINY = {
    "name": "tune_tiny",
    "description": "A tiny tuning study of the tests.",
    "scenario": "paper_sim_nominal",
    "controllers": ["pid"],
    "duration_s": 1.0,
    "samples": 2,
    "seed": 0,
    "divergence_bound_m": 0.01,
    "uncertain": {"plant.bulk_modulus_pa": {"uniform": [483.0e6, 897.0e6]},
                  "command_delay_s": {"uniform": [0.0, 1.0e-3]}},
    "tune": {"gains": {"kp_v_per_m": {"bounds": [50.0, 1000.0], "scale": "log"},
                       "velocity_ff_gain": {"bounds": [0.5, 1.2]}},
             "objective": {"metric": "leg_error_max_m", "percentile": 95, "saturation_weight": 10.0,
                           "failure_penalty_m": 1.0},
             "optimizer": {"method": "differential_evolution", "popsize": 2, "maxiter": 1, "seed": 0}},
}


def _write(tmp_path, data, name="bad.yaml") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _tiny(**tune_edit) -> dict:
    data = json.loads(json.dumps(TINY))
    for dotted, value in tune_edit.items():
        node = data["tune"]
        *head, last = dotted.split("__")
        for k in head:
            node = node[k]
        node[last] = value
    return data


def _config_bytes() -> dict[str, bytes]:
    return {str(p.relative_to(REPO)): p.read_bytes() for p in sorted((REPO / "config").rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------- parser
@pytest.mark.parametrize("data, key, problem", [
    (_tiny(gains__kp_v_per_m={"bounds": [1000.0, 50.0], "scale": "log"}), "tune.gains.kp_v_per_m.bounds",
     "low < high"),
    (_tiny(gains__kp_gain={"bounds": [1.0, 2.0]}), "tune.gains.kp_gain", "unknown gain of pid"),
    (_tiny(gains__derivative_on={"bounds": [1.0, 2.0]}), "tune.gains.derivative_on", "unknown gain of pid"),
    (_tiny(gains__kp_v_per_m={"bounds": [0.0, 100.0], "scale": "log"}), "tune.gains.kp_v_per_m.bounds",
     "log scale needs low > 0"),
    (_tiny(gains__kp_v_per_m={"bounds": [50.0, 1000.0], "scale": "ln"}), "tune.gains.kp_v_per_m.scale",
     "linear, log"),
    (_tiny(gains__kp_v_per_m={"bounds": [50.0]}), "tune.gains.kp_v_per_m.bounds", "[low, high]"),
    (_tiny(gains__kp_v_per_m={"range": [50.0, 1000.0]}), "tune.gains.kp_v_per_m.range", "unknown key"),
    (_tiny(gains__kp_v_per_m={"bounds": [300.0, 1000.0]}), "tune.gains.kp_v_per_m.bounds",
     "the config's value 205.737 lies outside"),
    (_tiny(gains={}), "tune.gains", "non-empty mapping"),
    (_tiny(colour="red"), "tune.colour", "unknown key"),
    (_tiny(objective__metric="leg_error_p99_m"), "tune.objective.metric", "must be one of"),
    (_tiny(objective__percentile=101), "tune.objective.percentile", "[0, 100]"),
    (_tiny(objective__failure_penalty_m=0.0), "tune.objective.failure_penalty_m", "> 0"),
    (_tiny(objective__saturation_weight=-1.0), "tune.objective.saturation_weight", ">= 0"),
    (_tiny(objective__diverged_term="metric"), "tune.objective.diverged_term", "penalty, penalty_plus_metric"),
    (_tiny(optimizer__method="nelder_mead"), "tune.optimizer.method", "differential_evolution"),
    (_tiny(optimizer__popsize=0), "tune.optimizer.popsize", "integer >= 1"),
    (_tiny(optimizer__maxiter=-1), "tune.optimizer.maxiter", "integer >= 0"),
    (_tiny(optimizer__start_from_config="yes"), "tune.optimizer.start_from_config", "true or false"),
    ({**_tiny(), "controllers": ["pid", "ncfs"]}, "controllers", "tunes one variant"),
    ({**_tiny(), "tune": [1, 2]}, "tune", "must be a mapping"),
])
def test_a_bad_tuning_study_is_refused_naming_the_file_and_the_key(tmp_path, data, key, problem):
    path = _write(tmp_path, data)
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert str(err.value).startswith(f"{path}: {key}: "), str(err.value)
    assert problem in str(err.value), str(err.value)


def test_a_missing_optimizer_seed_is_refused(tmp_path):
    data = _tiny()
    del data["tune"]["optimizer"]["seed"]
    path = _write(tmp_path, data)
    with pytest.raises(StudyError, match=rf"^{path}: tune\.optimizer\.seed: missing required field"):
        load_study(path)


def test_the_cli_refuses_a_bad_tuning_study_before_any_run(tmp_path, capsys):
    from hexapod_tools.study_run import main
    path = _write(tmp_path, _tiny(gains__kp_v_per_m={"bounds": [1000.0, 50.0]}))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--workers", "1"]) == 2
    assert f"{path}: tune.gains.kp_v_per_m.bounds: must be [low, high] with low < high" in capsys.readouterr().err
    assert not out.exists()                           # no store, no cluster, no run


def test_the_study_files_parse_and_the_config_gains_are_the_variants(tmp_path):
    from hexapod_control.params import load_controller_config
    cfg = load_controller_config(REPO / "config" / "controllers.yaml")
    pid = load_study(TUNE_PID)
    assert pid.tune.section == "pid" and pid.tune.controller == "pid" and pid.n_samples == 8
    assert pid.tune.config_gains == {n: getattr(cfg.pid, n) for n in pid.tune.names}
    assert pid.tune.members == 15 and pid.tune.max_candidates == 1 + 15 * 10
    ncfs = load_study("tune_ncfs")
    assert ncfs.tune.section == "ncfs"
    assert ncfs.tune.config_gains == {n: getattr(cfg.ncfs, n) for n in ncfs.tune.names}
    other = yaml.safe_load(TUNE_PID.read_text())
    other["tune"]["optimizer"]["seed"] = 1
    assert pid.digest != load_study(_write(tmp_path, other, "tune_pid.yaml")).digest


def test_gains_decode_within_their_bounds_on_a_log_scale(tmp_path):
    tune = load_study(_write(tmp_path, _tiny(), "tiny.yaml")).tune
    kp, kff = tune.gains
    assert kp.log and not kff.log
    assert kp.bounds == pytest.approx((math.log10(50.0), 3.0))
    assert tune.decode([2.0, 0.7]) == pytest.approx({"kp_v_per_m": 100.0, "velocity_ff_gain": 0.7})
    assert tune.decode([5.0, -3.0]) == {"kp_v_per_m": 1000.0, "velocity_ff_gain": 0.5}   # clipped
    assert tune.decode(tune.encode(tune.config_gains)) == pytest.approx(tune.config_gains, rel=1e-12)


# --------------------------------------------------------------------------- objective
def test_the_objective_is_the_percentile_of_the_plant_terms_by_hand(tmp_path):
    from hexapod_tools.tuning import beats, objective, plant_term
    tune = load_study(_write(tmp_path, _tiny(), "tiny.yaml")).tune      # p95, weight 10, penalty 1 m
    ok = dict(status="ok", diverged=0, saturation_fraction=0.0)
    rows = [dict(ok, leg_error_max_m=v * 1e-3) for v in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)]
    rows.append(dict(ok, leg_error_max_m=8.0e-3, saturation_fraction=0.05))   # J = 8 mm x 1.5 = 12 mm
    assert plant_term(tune, rows[-1]) == pytest.approx(12.0e-3)
    # sorted J = 1..7, 12 mm; p95 at rank 0.95 x 7 = 6.65: 7 + 0.65 x (12 - 7) = 10.25 mm
    assert objective(tune, rows) == pytest.approx(10.25e-3)
    # a diverged or failed run counts the penalty, 1000 mm: sorted 1..7, 1000 mm
    diverged = dict(ok, leg_error_max_m=2e-3, diverged=1)
    assert plant_term(tune, diverged) == 1.0 and plant_term(tune, {"status": "failed", "leg_error_max_m": None}) == 1.0
    worse = rows[:3] + [diverged] + rows[3:7]
    assert objective(tune, worse) == pytest.approx(7.0e-3 + 0.65 * (1.0 - 7.0e-3))
    # two of them: p95 lies between the two largest, both 1000 mm
    assert objective(tune, rows[:6] + [diverged, diverged]) == pytest.approx(1.0)
    assert objective(tune, rows[:1]) == pytest.approx(1.0e-3)
    with pytest.raises(ValueError):
        objective(tune, [])
    # penalty_plus_metric: a diverged run 1 m + its metric, a failed one 1 m
    graded = dataclasses.replace(tune, diverged_term="penalty_plus_metric")
    assert plant_term(graded, diverged) == pytest.approx(1.002)
    assert plant_term(graded, {"status": "failed", "leg_error_max_m": None}) == 1.0
    assert objective(graded, rows[:6] + [diverged, dict(diverged, leg_error_max_m=0.25)]) == pytest.approx(
        1.002 + 0.65 * (1.25 - 1.002))
    assert beats(0.9, 1.0) and not beats(1.0, 1.0) and not beats(1.0 - 1e-13, 1.0)


# --------------------------------------------------------------------------- cluster
def _evaluations(out: pathlib.Path) -> list[dict]:
    db = sqlite3.connect(str(out / "runs.sqlite"))
    cur = db.execute("SELECT * FROM evaluations ORDER BY candidate, sample_index")
    names = [d[0] for d in cur.description]
    rows = [dict(zip(names, r)) for r in cur]
    db.close()
    return rows


def test_a_tiny_tuning_study_proposes_gains_in_bounds_and_compares_them_with_the_config(tmp_path, capsys):
    from hexapod_control.params import PIDParams
    from hexapod_tools.study_run import main
    from hexapod_tools.tuning import CONFIG, objective

    before = _config_bytes()
    path = _write(tmp_path, TINY, "tune_tiny.yaml")
    study = load_study(path)
    tune = study.tune
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--workers", "2", "--no-figures"]) == 0
    printed = capsys.readouterr().out
    assert _config_bytes() == before                  # nothing under config/ written

    rows = _evaluations(out)
    cands = {r["candidate"] for r in rows}
    assert CONFIG in cands and len(cands) == tune.max_candidates == 1 + 5 * 2   # the config's + 2 generations
    assert len(rows) == len(cands) * study.n_samples and all(r["status"] == "ok" for r in rows)
    assert len({r["worker"] for r in rows}) == 2
    assert all(r["saturation_fraction"] is not None for r in rows)

    summary = json.loads((out / "summary.json").read_text())
    config_m = objective(tune, [r for r in rows if r["candidate"] == CONFIG])
    assert summary["config"]["objective_m"] == pytest.approx(config_m, rel=1e-12)
    best = summary["proposed"]
    by_cand = {}
    for r in rows:
        by_cand.setdefault(r["candidate"], []).append(r)
    assert best["objective_m"] == pytest.approx(min(objective(tune, v) for v in by_cand.values()), rel=1e-9)
    assert best["objective_m"] <= config_m

    proposed = yaml.safe_load((out / "proposed_pid.yaml").read_text())
    assert list(proposed) == ["pid"]
    PIDParams.from_params(proposed["pid"])            # a valid pid section as controllers.yaml has it
    for g in tune.gains:
        v = proposed["pid"][g.name]
        assert math.isfinite(v) and g.low <= v <= g.high, (g.name, v)
        assert v == pytest.approx(best["gains"][g.name], rel=1e-12)
    assert proposed["pid"]["ki_v_per_m_s"] == 21757.8  # the untuned entries: the config's

    verdict = "beat" if summary["proposed_beats_config"] else "do not beat"
    for text in (printed, (out / "report.md").read_text()):
        assert f"config   gains (config/controllers.yaml): objective {1e3 * config_m:.6g} mm" in text
        assert "kp_v_per_m = 205.737, velocity_ff_gain = 0.967272" in text
        assert f"proposed gains (proposed_pid.yaml): objective {1e3 * best['objective_m']:.6g} mm" in text
        assert f"the proposed gains {verdict} the config's gains" in text
    lines = (out / "candidates.csv").read_text().splitlines()
    assert len(lines) == 1 + len(cands) and lines[1].startswith("0,config,205.737,0.967272,")
    assert len((out / "evaluations.csv").read_text().splitlines()) == 1 + len(rows)

    # stored runs are refused without --resume; --resume replays the optimizer and runs nothing
    assert main([str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    assert main([str(path), "--out", str(out), "--workers", "1", "--quiet", "--resume"]) == 0
    assert _evaluations(out) == rows
    assert json.loads((out / "summary.json").read_text())["proposed"] == best
    assert _config_bytes() == before
