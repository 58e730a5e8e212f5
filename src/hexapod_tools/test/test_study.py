"""Robustness studies: the study file's parser (every error names the file and the key),
the samples, and the runs on a real Dask LocalCluster of 2 worker processes: each (sample,
controller) stored exactly once, the numbers of a direct run_scenario call, a worker
killed mid-study, Ctrl-C of the driver then --resume."""
from __future__ import annotations

import json
import math
import os
import pathlib
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from hexapod_tools.study import StudyError, load_study, parse_study

REPO = pathlib.Path(__file__).resolve().parents[3]
SMOKE = REPO / "config" / "studies" / "smoke.yaml"


def _smoke_data() -> dict:
    return yaml.safe_load(SMOKE.read_text())


def _write(tmp_path, data, name="bad.yaml") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _edit(edit=None, drop=(), **unc) -> dict:
    data = _smoke_data()
    data.update(edit or {})
    for key in drop:
        data.pop(key)
    data["uncertain"].update(unc)
    return data


# --------------------------------------------------------------------------- parser
@pytest.mark.parametrize("data, key, problem", [
    (_edit({"colour": "red"}), "colour", "unknown key"),
    (_edit(drop=("scenario",)), "scenario", "missing required field"),
    (_edit({"scenario": "no_such_scenario"}), "scenario", "no such file or name"),
    (_edit({"controllers": ["ncfs", "lqr"]}), "controllers", "'lqr' is not a variant"),
    (_edit({"controllers": ["pid", "pid"]}), "controllers", "distinct"),
    (_edit({"duration_s": 0}), "duration_s", "must be > 0"),
    (_edit({"duration_s": "long"}), "duration_s", "finite number"),
    (_edit({"divergence_bound_m": -1.0}), "divergence_bound_m", "must be > 0"),
    (_edit({"samples": 0}), "samples", "integer >= 1"),
    (_edit({"seed": -1}), "seed", "integer >= 0"),
    (_edit({"sampler": "halton"}), "sampler", "lhs, sobol"),
    (_edit({"sampler": "sobol", "samples": 6}), "samples", "power of 2"),
    (_edit({"uncertain": {}}), "uncertain", "non-empty mapping"),
    (_edit(**{"plant.colour_pa": {"uniform": [0.0, 1.0]}}), "uncertain.plant.colour_pa", "unknown plant parameter"),
    (_edit(**{"plant.substeps": {"grid": [2.0, 4.0]}}), "uncertain.plant.substeps", "unknown plant parameter"),
    (_edit(**{"disturbance.std_n": {"uniform": [0.0, 1.0]}}), "uncertain.disturbance.std_n",
     "disturbance (paper) has no such field"),
    (_edit(**{"wind_m_s": {"uniform": [0.0, 1.0]}}), "uncertain.wind_m_s", "unknown quantity"),
    (_edit(**{"plant.coulomb_n": {"normal": [0.0, 1.0]}}), "uncertain.plant.coulomb_n", "uniform: [low, high]"),
    (_edit(**{"plant.coulomb_n": {"uniform": [5.0, 1.0]}}), "uncertain.plant.coulomb_n.uniform", "low < high"),
    (_edit(**{"plant.coulomb_n": {"uniform": [0.0, "x"]}}), "uncertain.plant.coulomb_n.uniform", "finite number"),
    (_edit(**{"plant.coulomb_n": {"grid": [1.0, 1.0]}}), "uncertain.plant.coulomb_n.grid", "distinct"),
    (_edit(**{"plant.payload_mass_kg": {"uniform": [-10.0, 500.0]}}), "uncertain.plant.payload_mass_kg.uniform",
     ">= 0 kg"),
    (_edit(**{"command_delay_s": {"uniform": [0.0, 0.002]}}), "uncertain.command_delay_s", "control_period_s"),
    # a range the plant refuses for some of its samples (a bulk modulus <= 0)
    (_edit(**{"plant.bulk_modulus_pa": {"uniform": [-1.0e9, 1.0e8]}}), "uncertain", "bulk_modulus_pa must be"),
])
def test_a_bad_study_is_refused_naming_the_file_and_the_key(tmp_path, data, key, problem):
    path = _write(tmp_path, data)
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert str(err.value).startswith(f"{path}: {key}: "), str(err.value)
    assert problem in str(err.value), str(err.value)


def test_a_study_error_is_a_value_error_and_a_missing_study_is_named(tmp_path):
    assert issubclass(StudyError, ValueError)
    with pytest.raises(StudyError, match="no such file or name .*smoke"):
        load_study("no_such_study")
    with pytest.raises(StudyError, match=f"{tmp_path / 'none.yaml'}: no such file"):
        load_study(tmp_path / "none.yaml")
    with pytest.raises(StudyError, match="study: the top level must be a mapping"):
        parse_study([1, 2])


def test_the_samples_cover_the_ranges_and_the_grids_cross_the_draws(tmp_path):
    data = _edit({"samples": 5}, **{"disturbance.amplitude_n": {"grid": [0.0, 5000.0]}})
    study = load_study(_write(tmp_path, data, "grid.yaml"))
    assert [q.name for q in study.quantities] == ["plant.bulk_modulus_pa", "plant.payload_mass_kg",
                                                  "command_delay_s", "disturbance.amplitude_n"]
    assert study.n_samples == 10 and study.n_runs == 20
    pts = study.points
    assert not pts.flags.writeable
    np.testing.assert_array_equal(pts[:5, 3], 0.0)
    np.testing.assert_array_equal(pts[5:, 3], 5000.0)
    np.testing.assert_array_equal(pts[:5, :3], pts[5:, :3])      # the same draws under each grid value
    # a Latin hypercube: one draw in each fifth of every range
    for col, (lo, hi) in enumerate([(483e6, 897e6), (0.0, 500.0), (0.0, 1e-3)]):
        bins = np.floor((pts[:5, col] - lo) / (hi - lo) * 5).astype(int)
        assert sorted(bins) == [0, 1, 2, 3, 4]
    # the sample's scenario carries the values; the delay comes apart
    sc, delay_s = study.run_inputs(7)
    v = study.values(7)
    assert sc.plant.overrides["bulk_modulus_pa"] == v["plant.bulk_modulus_pa"]
    assert sc.plant.payload_mass_kg == v["plant.payload_mass_kg"]
    assert dict(sc.disturbance.spec)["amplitude_n"] == 5000.0 and dict(sc.disturbance.spec)["kind"] == "paper"
    assert delay_s == v["command_delay_s"]
    # the base scenario is untouched
    assert dict(study.scenario.plant.overrides) == {} and study.scenario.plant.payload_mass_kg == 0.0


def test_a_task_carries_its_sample_as_plain_data_with_config_names_relative(smoke_study):
    import pickle

    from hexapod_kinematics.scenario import parse_scenario
    from hexapod_tools.study_run import task_specs
    specs = task_specs(smoke_study)
    assert [(s["sample_index"], s["controller"]) for s in specs] == [
        (i, c) for i in range(4) for c in ("ncfs", "pid")]
    spec = pickle.loads(pickle.dumps(specs[5]))
    assert spec["scenario"]["controllers_config"] == ["controllers.yaml"]
    sc = parse_scenario(spec["scenario"])
    want, delay_s = smoke_study.run_inputs(2)
    assert sc.to_dict() == want.to_dict() and spec["command_delay_s"] == delay_s


def test_the_hash_follows_the_study_and_the_sampler_is_seeded(tmp_path):
    a = load_study(_write(tmp_path, _smoke_data(), "a.yaml"))
    b = load_study(_write(tmp_path, _smoke_data(), "b.yaml"))
    c = load_study(_write(tmp_path, _edit({"seed": 1}), "c.yaml"))
    assert a.digest == b.digest and a.digest != c.digest
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)
    s = load_study(_write(tmp_path, _edit({"sampler": "sobol", "samples": 4}), "s.yaml"))
    assert s.n_samples == 4 and s.digest != a.digest


def test_the_cli_refuses_a_bad_study_before_any_run(tmp_path, capsys):
    from hexapod_tools.study_run import main
    path = _write(tmp_path, _edit(**{"plant.colour_pa": {"uniform": [0.0, 1.0]}}))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: uncertain.plant.colour_pa: unknown plant parameter" in err
    assert not out.exists()                           # no store, no cluster, no run


# --------------------------------------------------------------------------- cluster
def _db_rows(out: pathlib.Path) -> list[dict]:
    db = sqlite3.connect(str(out / "runs.sqlite"))
    cur = db.execute("SELECT * FROM runs ORDER BY sample_index, controller")
    names = [d[0] for d in cur.description]
    rows = [dict(zip(names, r)) for r in cur]
    db.close()
    return rows


def _assert_complete(study, rows):
    keys = [(r["sample_index"], r["controller"]) for r in rows]
    assert sorted(keys) == sorted((i, c) for i in range(study.n_samples) for c in study.controllers)
    assert len(set(keys)) == len(keys) == study.n_runs
    for r in rows:
        assert r["study_hash"] == study.digest
        assert r["status"] == "ok", r["error"]
        for m in ("leg_error_max_m", "leg_error_rms_m", "leg_error_max_before_m", "leg_error_rms_before_m"):
            assert math.isfinite(r[m]) and r[m] > 0.0, (m, r[m])
        assert r["leg_error_max_after_m"] is None          # 2 s: the load starts at 60 s


@pytest.fixture(scope="module")
def smoke_study():
    return load_study(SMOKE)


def test_the_smoke_study_on_two_workers_stores_each_run_once_with_run_scenarios_numbers(tmp_path, smoke_study):
    from hexapod_plant.scenario import plant_params
    from hexapod_tools.simulate import run_scenario
    from hexapod_tools.study_run import run_metrics, run_study

    study = smoke_study
    assert study.n_runs == 8
    assert run_study(study, tmp_path, workers=2, quiet=True) == 0
    rows = _db_rows(tmp_path)
    _assert_complete(study, rows)
    assert len({r["worker"] for r in rows}) == 2                 # both workers ran some
    # one sample run directly: the same numbers, bit for bit
    sc, delay_s = study.run_inputs(2)
    rec, _ = run_scenario(sc, "pid", duration_s=study.duration_s, command_delay_s=delay_s)
    direct = run_metrics(rec, plant_params(sc.plant).stroke_m, study.divergence_bound_m)
    stored = next(r for r in rows if r["sample_index"] == 2 and r["controller"] == "pid")
    for k, v in direct.items():
        assert stored[k] == (int(v) if isinstance(v, bool) else v), k
    assert json.loads(stored["values_json"]) == study.values(2)
    # the outputs
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runs_stored"] == 8 and summary["study_hash"] == study.digest
    for c in study.controllers:
        ent = summary["controllers"][c]
        assert ent["runs"] == 4 and ent["failures"] == 0
        vals = [r["leg_error_max_m"] for r in rows if r["controller"] == c]
        assert ent["leg_error_max_m"]["max"] == max(vals)
        assert ent["fraction_diverged"] == sum(r["diverged"] for r in rows if r["controller"] == c) / 4
    lines = (tmp_path / "runs.csv").read_text().splitlines()
    assert len(lines) == 9 and "plant.bulk_modulus_pa" in lines[0]
    assert (tmp_path / "figures" / "errors.png").stat().st_size > 0
    assert (tmp_path / "figures" / "scatter.png").stat().st_size > 0
    assert "| pid | 4 | 0 |" in (tmp_path / "report.md").read_text()
    # stored runs are refused without --resume; --resume with nothing missing runs nothing
    assert run_study(study, tmp_path, workers=1, quiet=True) == 2
    assert run_study(study, tmp_path, workers=1, resume=True, quiet=True) == 0
    assert _db_rows(tmp_path) == rows


def test_a_worker_killed_mid_study_still_gives_every_run_exactly_once(tmp_path, smoke_study):
    from hexapod_tools.study_run import RunStore, close_client, execute, start_client, task_specs

    study = smoke_study
    store = RunStore(tmp_path / "runs.sqlite")
    session = store.register(study)
    client = start_client(workers=2)
    killed = []
    try:
        pids = client.run(os.getpid)                 # worker address -> pid
        assert len(pids) == 2

        def on_result(row):
            store.store(row, session)
            if not killed:                           # the first result: kill the other worker
                other = [p for a, p in pids.items() if not row["worker"].endswith(f":{p}")]
                victim = other[0] if other else next(iter(pids.values()))
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        execute(client, task_specs(study), on_result, retries=2)
        workers_after = client.run(os.getpid)
    finally:
        close_client(client)
    rows = store.rows(study.digest)
    store.close()
    assert len(killed) == 1
    _assert_complete(study, rows)
    assert killed[0] not in workers_after.values()   # the nanny started a new worker process


def test_ctrl_c_of_the_driver_keeps_what_finished_and_resume_runs_only_the_rest(tmp_path):
    # the smoke study with 30 s runs (~0.5 s each): the Ctrl-C after the first stored run
    # comes seconds before the last (with 2 s runs all eight were done within ~0.3 s of the
    # first, and a Ctrl-C once found nothing left to stop)
    path = _write(tmp_path, dict(_smoke_data(), duration_s=30.0), name="smoke_30s.yaml")
    study = load_study(path)
    out = tmp_path / "out"
    # the driver imports what this process does (the installed packages under scripts/test.sh,
    # whose compiled kernels setup.sh cached; the sources' own cache would be compiled here)
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "hexapod_tools.study_run", str(path), "--workers", "1", "--out", str(out),
           "--no-figures", "--quiet"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    db = out / "runs.sqlite"
    deadline = time.monotonic() + 120.0
    try:
        while time.monotonic() < deadline:           # wait for the first stored run
            if db.exists():
                try:
                    if _db_rows(out):
                        break
                except sqlite3.OperationalError:     # the table not created yet
                    pass
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        else:
            pytest.fail("no run stored in 120 s")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    before = _db_rows(out)
    assert 1 <= len(before) < study.n_runs, len(before)
    assert all(r["session"] == 1 for r in before)
    # without --resume: refused, nothing run
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and "--resume" in again.stderr
    resumed = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    after = _db_rows(out)
    _assert_complete(study, after)
    # the runs stored before are untouched (same rows, same timestamps); the rest is new
    by_key = {(r["sample_index"], r["controller"]): r for r in after}
    for r in before:
        assert by_key[(r["sample_index"], r["controller"])] == r
    sessions = [r["session"] for r in after]                 # the refused invocation opened none
    assert sessions.count(1) == len(before)
    assert sessions.count(2) == study.n_runs - len(before)
