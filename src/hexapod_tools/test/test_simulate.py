"""Closed-loop simulator, scenarios, tuned PID and bench (short runs, fixed seeds)."""
import json
import math
import pathlib

import numpy as np
import pytest

from hexapod_control.scenario import controller_configs
from hexapod_tools.simulate import ScenarioError, load_scenario, main, run_scenario, validate_scenario

ROOT = pathlib.Path(__file__).resolve().parents[3]


def _raw(name):
    return load_scenario(name).to_dict()


def _leg_err(rec, t0=0.0):
    m = rec.t_s >= t0
    return float(np.max(np.abs(rec.stroke_true_m[m] - rec.stroke_desired_m[m])))


@pytest.mark.parametrize("name", ["paper_sim", "paper_sim_nominal", "paper_circle", "paper_rot", "guo_rot"])
def test_every_scenario_file_is_valid(name):
    sc = load_scenario(name)
    assert {"ncfs", "ncfo", "pid", "ncfs_paper_gains"} <= set(controller_configs(sc))
    assert sc.duration_s > 0 and isinstance(sc.seed, int)


@pytest.mark.parametrize("name", ["paper_circle", "paper_rot", "guo_rot"])
def test_rig_scenarios_layer_the_rig_file_over_the_defaults(name):
    # controllers_config [controllers.yaml, controllers_rig.yaml]: the rig file overrides the
    # sliding-mode laws' sections it names, entry by entry; everything else (the tuned PID,
    # lambda, the adaptation rates) stays the defaults'.
    import yaml
    from hexapod_control.params import ControllerConfig
    base = ControllerConfig.from_params(yaml.safe_load((ROOT / "config" / "controllers.yaml").read_text()))
    rig = yaml.safe_load((ROOT / "config" / "controllers_rig.yaml").read_text())
    sc = load_scenario(name)
    configs = controller_configs(sc)
    _, cfg = configs["ncfs"]
    assert cfg.pid == base.pid and configs["pid"][1].pid == base.pid
    for law in ("ncfs", "ncfo"):
        _, c = configs[law]
        sm = getattr(c, law)
        for key, value in rig[law].items():
            if key != "adaptation":
                assert getattr(sm, key) == pytest.approx(float(value)), (law, key)
        assert sm.lambda_1_s == base.ncfs.lambda_1_s
        np.testing.assert_array_equal(sm.adaptation.adaptation_gain, base.ncfs.adaptation.adaptation_gain)
        np.testing.assert_allclose(sm.adaptation.theta_before_start, [float(v) for v in rig[law]["adaptation"]["theta_before_start"]])
    for key, value in rig["estimators"].items():
        assert getattr(cfg.estimators, key) == pytest.approx(value if isinstance(value, bool) else float(value)), key
    # a variant's own overrides come last
    paper = controller_configs(sc)["ncfs_paper_gains"][1].ncfs
    assert (paper.switching_gain_m_s3, paper.boundary_layer_m_s2, paper.velocity_lead_s) == (3.0, 0.1, 0.0)


def test_paper_sim_scenario_is_the_papers_setup():
    sc = load_scenario("paper_sim")
    assert sc.duration_s >= 100.0
    assert sc.plant.profile == "paper"
    assert sc.disturbance.spec["onset_s"] == 60.0 and sc.disturbance.spec["amplitude_n"] == 2500.0
    law, cfg = controller_configs(sc)["ncfs"]
    ad = cfg.ncfs.adaptation
    assert ad.enabled and ad.start_time_s == 40.0
    np.testing.assert_allclose(ad.theta_hat0, [3e7, 0.0, 0.05, 3.0])
    # NCFS and NCFO: the same law and gains (they differ only in where F_d comes from)
    for f in ("lambda_1_s", "boundary_layer_m_s2", "switching_gain_m_s3", "velocity_lead_s"):
        assert getattr(cfg.ncfs, f) == getattr(cfg.ncfo, f)
    paper = controller_configs(sc)["ncfs_paper_gains"][1].ncfs
    assert (paper.switching_gain_m_s3, paper.boundary_layer_m_s2, paper.lambda_1_s) == (1.2, 0.1, 20.0)


def test_run_scenario_is_deterministic_for_a_seed():
    sc = load_scenario("paper_circle")          # realistic plant: sensor noise depends on the seed
    a, _ = run_scenario(sc, "ncfs", duration_s=0.3, seed=5)
    b, _ = run_scenario(sc, "ncfs", duration_s=0.3, seed=5)
    c, _ = run_scenario(sc, "ncfs", duration_s=0.3, seed=6)
    for name in ("pose_true", "stroke_measured_m", "valve_input", "sliding_variable", "theta_hat"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.valve_input, c.valve_input)      # pressure noise (5 kPa > 76 Pa LSB) differs
    assert a.n_steps == 150 and a.t_s[1] - a.t_s[0] == pytest.approx(0.002)


def test_ncfs_tracks_a_short_undisturbed_run():
    rec, wall = run_scenario(load_scenario("paper_sim_nominal"), "ncfs", duration_s=3.0)
    assert wall > 0
    assert _leg_err(rec) < 1.0e-3           # observed ~0.1 mm; PID/NCFS comparison is docs/FINDINGS.md's
    assert not np.any(np.abs(rec.valve_input) >= 10.0)


def _short_disturbance_raw():
    """paper_sim_nominal with the paper's 2500 N load from 1 s (raw, to edit and validate)."""
    raw = _raw("paper_sim_nominal")
    raw["disturbance"] = {"kind": "paper", "onset_s": 1.0, "amplitude_n": 2500.0, "omega_rad_s": math.pi}
    return raw


def test_ncfs_beats_ncfo_under_a_short_disturbance():
    sc = validate_scenario(_short_disturbance_raw())
    ncfs, _ = run_scenario(sc, "ncfs", duration_s=2.5)
    ncfo, _ = run_scenario(sc, "ncfo", duration_s=2.5)
    assert ncfs.disturbance_onset_s == 1.0
    assert np.max(np.abs(ncfs.disturbance_n)) > 1000.0
    e_s, e_o = _leg_err(ncfs, 1.0), _leg_err(ncfo, 1.0)
    # Loose on purpose (the full comparison is docs/FINDINGS.md's).  Under the paper's 2500 N
    # tension the cap chambers cavitate (P1 = 0) ~0.3 s after the onset at P_s = 2 MPa;
    # with cavitation_clamp_pa NCFS stays at ~0.4 mm (without it, 0.11 m).
    assert e_s < e_o / 3.0, (e_s, e_o)
    assert e_s < 2e-3, e_s
    early = (ncfs.t_s >= 1.0) & (ncfs.t_s < 1.25)
    e_early = np.abs(ncfs.stroke_true_m[early] - ncfs.stroke_desired_m[early]).max()
    o_early = np.abs(ncfo.stroke_true_m[early] - ncfo.stroke_desired_m[early]).max()
    assert e_early < o_early / 3.0, (e_early, o_early)


@pytest.mark.parametrize("bias_state", [True, False], ids=["bias-state", "no-bias-state"])
def test_ncfo_is_bounded_under_the_load_only_with_the_bias_state(bias_state):
    """NCFO's observer leaves part of the unmodelled load in F_d; the force-balance
    acceleration is then biased, the aided velocity too, and the law multiplies that by
    theta1 phi1 ~ 7e5 1/s^2 (controllers.yaml, estimators).  With the bias state the
    error stays bounded; without it the legs run away (into the end stops within ~1 s
    in the full run)."""
    raw = _short_disturbance_raw()
    ncfo = raw["controllers"]["ncfo"]
    ncfo["estimators"] = {"acceleration_bias_estimation": bias_state}
    sc = validate_scenario(raw)
    assert controller_configs(sc)["ncfo"][1].estimators.acceleration_bias_estimation is bias_state
    rec, _ = run_scenario(sc, "ncfo", duration_s=2.0)
    before = float(np.max(np.abs(rec.stroke_true_m - rec.stroke_desired_m)[rec.t_s < 1.0]))
    after = _leg_err(rec, 1.0)
    assert before < 0.5e-3, before       # undisturbed, both track
    if bias_state:
        assert after < 10e-3, after
    else:
        assert after > 30e-3, after


def test_simulate_cli_writes_metrics_npz_and_figures(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["paper_sim", "--controller", "pid", "--duration", "0.2", "--out", str(out), "--quiet"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["controller"] == "pid" and m["duration_s"] == pytest.approx(0.2)
    assert (out / "run.npz").exists()
    for f in ("position_errors.png", "leg_errors.png", "valve_inputs.png"):
        assert (out / f).stat().st_size > 1000
    assert "pid" in capsys.readouterr().out


def test_simulate_without_a_terminal_shows_a_line_per_10_percent(tmp_path):
    """The CLI as a script or CI runs it: stderr not a terminal, so one progress line at
    each 10 % of the simulated time, none with --quiet."""
    import subprocess
    import sys

    def run(*extra):
        return subprocess.run([sys.executable, "-m", "hexapod_tools.simulate", "paper_sim", "--controller",
                               "pid", "--duration", "1.0", "--out", str(tmp_path / "o"), "--no-figures", *extra],
                              capture_output=True, text=True, timeout=300)

    r = run()
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("paper_sim/pid: ")]
    assert [int(ln.split()[1]) for ln in lines] == list(range(10, 101, 10)), r.stderr
    assert "1.0 of 1.0 sim s" in lines[-1] and "sim s per wall s" in lines[-1] and "\r" not in r.stderr
    q = run("--quiet")
    assert q.returncode == 0 and "paper_sim/pid: " not in q.stderr


def test_simulate_cli_all_writes_report(tmp_path):
    raw = _raw("paper_sim")
    raw["controllers"] = {"pid": {"law": "pid"}, "ncfs": {"law": "ncfs"}}
    p = tmp_path / "two.yaml"
    import yaml
    p.write_text(yaml.safe_dump(raw))
    rc = main([str(p), "--duration", "0.1", "--out", str(tmp_path / "o"), "--no-figures", "--quiet"])
    assert rc == 0
    assert (tmp_path / "o" / "report.md").exists()
    assert (tmp_path / "o" / "ncfs" / "metrics.json").exists() and (tmp_path / "o" / "pid" / "run.npz").exists()


@pytest.mark.parametrize("edit, field", [
    ({"duration_s": -1.0}, "duration_s"),
    ({"seed": "x"}, "seed"),
    ({"colour": 1}, "colour"),
    ({"plant": {"profile": "nope"}}, "plant.profile"),
    ({"trajectory": {"type": "paper_sim", "period_s": -2}}, "trajectory"),
    ({"controllers": {"a": {"law": "lqr"}}}, "controllers.a.law"),
    ({"controllers": {"a": {"law": "ncfs", "ncfs": {"switching_gain_m_s3": -1}}}}, "controllers.a.ncfs.switching_gain_m_s3"),
    ({"controllers_config": []}, "controllers_config"),
    ({"controllers_config": ["controllers.yaml", 3]}, "controllers_config"),
    ({"controllers_config": ["controllers.yaml", "no_such_file.yaml"]}, "controllers_config"),
])
def test_simulate_refuses_a_bad_scenario_naming_the_field(tmp_path, capsys, edit, field):
    import yaml
    raw = _raw("paper_sim")
    raw.update(edit)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        load_scenario(p)
    rc = main([str(p), "--out", str(tmp_path / "o"), "--quiet"])
    assert rc != 0
    assert field in capsys.readouterr().err


def test_tuned_pid_gains_are_finite_and_give_a_stable_loop():
    from hexapod_control.params import load_controller_config
    cfg = load_controller_config(ROOT / "config" / "controllers.yaml")
    g = cfg.pid
    vals = [g.kp_v_per_m, g.ki_v_per_m_s, g.kd_v_s_per_m, g.derivative_tau_s, g.velocity_ff_gain]
    assert all(math.isfinite(v) for v in vals) and g.kp_v_per_m > 0
    text = (ROOT / "config" / "controllers.yaml").read_text()
    assert "# [tune_pid] tuned by" in text
    rec, _ = run_scenario(load_scenario("paper_sim"), "pid", duration_s=2.0)
    assert _leg_err(rec) < 1.0e-3
    e = np.abs(rec.stroke_true_m - rec.stroke_desired_m).max(axis=1)
    assert e[-100:].max() <= 2.0 * e[:500].max() + 1e-4   # not growing
    assert not np.any(np.abs(rec.valve_input) >= 10.0)


def test_adaptation_switches_on_from_theta_hat0_at_start_time():
    raw = _raw("paper_sim")
    for law in ("ncfs",):
        raw["controllers"] = {"ncfs": {"law": "ncfs", "ncfs": {"adaptation": {"start_time_s": 0.1}}}}
    sc = validate_scenario(raw)
    rec, _ = run_scenario(sc, "ncfs", duration_s=0.2)
    k = int(round(0.1 / 0.002))
    np.testing.assert_allclose(rec.theta_hat[k - 1, 0], [3.45e7, 0.0, 0.05, 2.45])
    assert not np.allclose(rec.theta_hat[k, 0], [3.45e7, 0.0, 0.05, 2.45])
    assert np.all(rec.theta_hat >= rec.theta_min - 1e-9) and np.all(rec.theta_hat <= rec.theta_max + 1e-9)


def test_bench_reports_rtf_and_split():
    from hexapod_tools import bench
    r = bench.run("paper_sim", "ncfs", 0.1)
    assert r["steps"] == 50 and r["real_time_factor"] > 0
    assert set(r["per_step_us"]) == {"plant", "controller", "kinematics", "record"}
    assert abs(sum(r["fraction"].values()) - 1.0) < 0.01


def test_command_delay_is_validated_and_felt(tmp_path, capsys):
    """command_delay_s (the realtime graph's sample-to-command delay) holds u_{k-1} for
    that long into period k: refused outside [0, dt); NCFS, whose law cancels the stiff
    hydraulic term assuming the hold starts at the sample, loses accuracy with it, the
    PID hardly (measured here: 10 s of paper_sim, 1 ms: NCFS 0.20 -> 0.85 mm, PID
    0.030 -> 0.034 mm; test_delay_compensation.py has the compensated law)."""
    sc = load_scenario("paper_sim")
    for bad in (-1e-4, 0.002, float("nan")):
        with pytest.raises(ValueError, match="command_delay_s"):
            run_scenario(sc, "pid", duration_s=0.1, command_delay_s=bad)
    assert main(["paper_sim", "--controller", "pid", "--duration", "0.1", "--command-delay-ms", "2",
                 "--out", str(tmp_path), "--quiet"]) == 2
    assert "command-delay-ms" in capsys.readouterr().err
    err = {}
    for law in ("ncfs", "pid"):
        for d in (0.0, 1e-3):
            rec, _ = run_scenario(sc, law, duration_s=4.0, command_delay_s=d)
            err[law, d] = _leg_err(rec)
    assert err["ncfs", 1e-3] > 2.0 * err["ncfs", 0.0], err
    assert err["pid", 1e-3] < 1.5 * err["pid", 0.0], err


def test_the_loops_samples_are_what_the_constructors_build():
    # the loop's LegSensors/LegReference skip the constructors' copies: the plant measures
    # into the kernels' block, strokes in place, a view of it; same fields, same read-only
    # float64 blocks (so the step kernels see one array type), same values
    import hexapod_kinematics as hk
    import numba
    from hexapod_control import kernels
    from hexapod_control.interface import LegReference, LegSensors
    from hexapod_plant.scenario import plant_from_scenario
    g = hk.Geometry()
    for profile in ("paper_sim", "paper_circle"):      # ideal and realistic sensors
        plant = plant_from_scenario(load_scenario(profile), geometry=g, inertia=hk.PlatformInertia())
        plant.step(np.full(6, 0.3), 0.002)
        meas = plant.measure()
        want = LegSensors(np.asarray(meas.leg_length_m) - g.q0_m, meas.cap_pressure_pa, meas.rod_pressure_pa,
                          meas.load_force_n, meas.supply_pressure_pa)
        buf = np.zeros((kernels.IN_ROWS, 6))
        buf[kernels.IN_MISC, 0] = plant.measure_into(buf[kernels.IN_X:kernels.IN_F + 1])
        np.subtract(buf[kernels.IN_X], g.q0_m, out=buf[kernels.IN_X])
        got = LegSensors.from_block(buf)
        assert sorted(vars(got)) == sorted(vars(want))
        for name, v in vars(want).items():
            w = getattr(got, name)
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(w, v, err_msg=name)
                assert numba.typeof(w) == numba.typeof(v), name
            else:
                assert w == v, name
    block = np.random.default_rng(1).standard_normal((3, 5, 6))
    block.setflags(write=False)
    want, got = LegReference(*block[1, 1:]), LegReference.from_block(block[1, 1:])
    assert sorted(vars(got)) == sorted(vars(want))
    for name, v in vars(want).items():
        np.testing.assert_array_equal(getattr(got, name), v, err_msg=name)
        assert numba.typeof(getattr(got, name)) == numba.typeof(v), name


def test_chunks_and_hooks_see_the_step_by_step_loop(monkeypatch):
    # references computed a chunk at a time equal LegReferenceGenerator.update per step
    # (what the lockstep graph's kinematics node does); any chunk length gives one record
    import hexapod_tools.simulate as sim
    from hexapod_kinematics.reference import LegReferenceGenerator
    sc = load_scenario("paper_circle")
    traj = sc.trajectory.build()
    gen = LegReferenceGenerator(sim._geometry(), stroke_margin_m=0.0)
    seen = []

    def hook(k, t, meas, sens, ref, out, plant):
        assert t == k * 0.002
        r = gen.update(*traj.evaluate(t))
        for a, b in ((ref.stroke_m, r.stroke_m), (ref.velocity_m_s, r.velocity_m_s),
                     (ref.acceleration_m_s2, r.acceleration_m_s2), (ref.jerk_m_s3, r.jerk_m_s3)):
            np.testing.assert_array_equal(a, b)
        seen.append(sens.stroke_m.copy())

    def ideal_velocity(sens, plant):
        from hexapod_control.interface import LegSensors
        return LegSensors(sens.stroke_m + 1e-6, sens.cap_pressure_pa, sens.rod_pressure_pa, sens.load_force_n,
                          sens.supply_pressure_pa, stroke_velocity_m_s=plant.truth().stroke_velocity_m_s)

    whole, _ = run_scenario(sc, "ncfs", duration_s=0.1, hook=hook, sensors_fn=ideal_velocity)
    np.testing.assert_array_equal(whole.stroke_measured_m, np.array(seen))     # what sensors_fn returned
    plain, _ = run_scenario(sc, "ncfs", duration_s=0.1)
    monkeypatch.setattr(sim, "_CHUNK", 7)
    chunked, _ = run_scenario(sc, "ncfs", duration_s=0.1)
    seen.clear()
    chunked_fn, _ = run_scenario(sc, "ncfs", duration_s=0.1, hook=hook, sensors_fn=ideal_velocity)
    for name in ("t_s", "pose_desired", "pose_true", "stroke_desired_m", "stroke_true_m", "stroke_measured_m",
                 "valve_input", "sliding_variable", "theta_hat", "load_force_n", "disturbance_n"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(plain, name), err_msg=name)
        np.testing.assert_array_equal(getattr(chunked_fn, name), getattr(whole, name), err_msg=name)
    assert not np.array_equal(whole.valve_input, plain.valve_input)


@pytest.mark.parametrize("scenario, delay_s", [("paper_sim", 0.0), ("paper_circle", 0.0), ("paper_sim", 7e-4)])
@pytest.mark.parametrize("law", ["ncfs", "ncfo", "pid"])
def test_block_loop_records_what_the_object_loop_records(monkeypatch, scenario, delay_s, law):
    # without a hook the controller steps on the loop's blocks (step_block); a hook that does
    # nothing makes it step on per-step LegSensors/LegReference (step): the same bit for bit
    import hexapod_tools.simulate as sim
    monkeypatch.setattr(sim, "_CHUNK", 40)                      # chunk boundaries inside the run
    sc = load_scenario(scenario)
    blocks, _ = run_scenario(sc, law, duration_s=0.2, command_delay_s=delay_s, compensate_delay=delay_s > 0)
    objects, _ = run_scenario(sc, law, duration_s=0.2, command_delay_s=delay_s, compensate_delay=delay_s > 0,
                              hook=lambda *args: None)
    for name in ("t_s", "pose_desired", "pose_true", "stroke_desired_m", "stroke_true_m", "stroke_measured_m",
                 "valve_input", "sliding_variable", "theta_hat", "load_force_n", "disturbance_n"):
        np.testing.assert_array_equal(getattr(blocks, name), getattr(objects, name), err_msg=name)


def test_step_block_refuses_what_step_refuses():
    # a non-finite sample or time: the safe output's values, state untouched
    import hexapod_kinematics as hk
    from hexapod_control import kernels
    from hexapod_control.interface import LegReference, LegSensors
    from hexapod_tools.simulate import build_controller
    cfgs = controller_configs(load_scenario("paper_sim"))
    x = np.full(6, 0.25)
    for law in ("ncfs", "ncfo", "pid"):
        ctl = build_controller(law, cfgs[law][1], hk.Geometry())
        ctl.reset(x)
        sens = LegSensors(x, np.full(6, 1e6), np.full(6, 0.9e6), np.full(6, 1e3), 2e6)
        ref = LegReference.hold(x)
        bad = sens._kernel.copy()
        bad[kernels.IN_P1, 2] = np.nan
        bad.setflags(write=False)
        state = ctl._state.copy()
        for t, s in ((0.0, bad), (np.nan, sens._kernel)):
            out, th = np.full((4, 6), 7.0), np.full((6, 4), 7.0 if law != "pid" else 0.0)
            bits = ctl.step_block(t, 0.002, s, ref._kernel, out, th)
            assert bits & kernels.REJECTED
            assert not out.any()
            safe = ctl.step(t, 0.002, LegSensors.from_block(s.copy()) if s is bad else sens, ref)
            assert safe.input_rejected
            np.testing.assert_array_equal(th, safe.theta_hat)
            np.testing.assert_array_equal(ctl._state, state)
        out, th = np.empty((4, 6)), np.zeros((6, 4))
        ctl.step_block(0.0, 0.002, sens._kernel, ref._kernel, out, th)
        ctl._state[...] = state
        want = ctl.step(0.0, 0.002, sens, ref)
        for row, name in enumerate(("u", "e", "s", "load_force_used_n")):
            np.testing.assert_array_equal(out[row], getattr(want, name))
        np.testing.assert_array_equal(th, want.theta_hat)


def test_plant_and_controller_start_from_the_one_nominal_cylinder(tmp_path, monkeypatch):
    """config/table1.yaml is read by both sides (no copies in plant.yaml or
    controllers.yaml), the library defaults agree with it, and a change there reaches both."""
    import shutil

    from hexapod_control.hydraulics import HydraulicConstants
    from hexapod_control.params import load_controller_config
    from hexapod_kinematics.config import nominal_cylinder
    from hexapod_plant.params import PlantParams, load_profile

    cyl = nominal_cylinder()
    plant, model = load_profile("paper"), load_controller_config(ROOT / "config" / "controllers.yaml").hydraulics
    for key, value in cyl.items():
        assert getattr(plant, key) == value == getattr(PlantParams(), key), key
    for key in ("cap_area_m2", "rod_area_m2", "cap_dead_volume_m3", "rod_dead_volume_m3", "stroke_m",
                "supply_pressure_pa", "piston_mass_kg"):
        assert getattr(model, key) == cyl[key] == getattr(HydraulicConstants(), key), key
    assert model.return_pressure_pa == cyl["tank_pressure_pa"]
    for name in ("plant.yaml", "controllers.yaml"):
        assert "cap_dead_volume_m3:" not in (ROOT / "config" / name).read_text(), name
    conf = tmp_path / "config"
    shutil.copytree(ROOT / "config", conf)
    (conf / "table1.yaml").write_text((conf / "table1.yaml").read_text().replace(
        "cap_dead_volume_m3: 2.0e-4", "cap_dead_volume_m3: 3.0e-4"))
    monkeypatch.setenv("HEXAPOD_CONFIG_DIR", str(conf))
    sc = load_scenario("paper_sim")
    from hexapod_control.scenario import controller_configs
    from hexapod_plant.scenario import plant_from_scenario
    assert controller_configs(sc)["ncfs"][1].hydraulics.cap_dead_volume_m3 == 3.0e-4
    assert plant_from_scenario(sc).params.cap_dead_volume_m3 == 3.0e-4


def test_block_loop_only_for_the_step_beside_step_block():
    # a controller whose step is replaced (on the instance, or in a subclass) runs the object loop
    import hexapod_kinematics as hk
    from hexapod_control.sliding_mode import NCFSController
    from hexapod_tools.simulate import _steps_on_blocks, build_controller
    cfgs = controller_configs(load_scenario("paper_sim"))
    for law in ("ncfs", "ncfo", "pid"):
        assert _steps_on_blocks(build_controller(law, cfgs[law][1], hk.Geometry()))
    ctl = build_controller("ncfs", cfgs["ncfs"][1], hk.Geometry())
    ctl.step = ctl.step
    assert not _steps_on_blocks(ctl)

    class Custom(NCFSController):
        def step(self, t_s, dt_s, sensors, ref):
            return super().step(t_s, dt_s, sensors, ref)

    c = cfgs["ncfs"][1]
    assert not _steps_on_blocks(Custom(c.ncfs, c.hydraulics, c.estimators))
    assert not _steps_on_blocks(object())
