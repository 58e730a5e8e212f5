"""The scenario file parsed once into frozen dataclasses; every error names the file and
the key; the one config locator."""
from __future__ import annotations

import dataclasses
import pathlib

import pytest
import yaml

from hexapod_kinematics import config
from hexapod_kinematics.scenario import ScenarioError, find_scenario, load_scenario, parse_scenario

REPO = pathlib.Path(__file__).resolve().parents[3]


def _write(tmp_path, edit=None, drop=()):
    data = yaml.safe_load((REPO / "config" / "scenarios" / "paper_sim.yaml").read_text())
    data.update(edit or {})
    for key in drop:
        data.pop(key)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("edit, drop, key, problem", [
    ({"colour": "red"}, (), "colour", "unknown key"),
    ({"duration_s": "long"}, (), "duration_s", "must be a finite number"),
    ({"duration_s": -1.0}, (), "duration_s", "must be > 0"),
    ({}, ("duration_s",), "duration_s", "missing required field"),
    ({"seed": 1.5}, (), "seed", "integer"),
    ({"control_period_s": 0.0}, (), "control_period_s", "must be > 0"),
    ({"plant": {"profile": "paper", "colour": 1}}, (), "plant.colour", "unknown key"),
    ({"plant": {"profile": 3}}, (), "plant.profile", "profile name"),
    ({"plant": {"profile": "paper", "payload_mass_kg": -1.0}}, (), "plant.payload_mass_kg", ">= 0"),
    ({"plant": {"profile": "paper", "payload_mass_kg": "heavy"}}, (), "plant.payload_mass_kg", "finite number"),
    ({"disturbance": 4}, (), "disturbance", "name or a mapping"),
    ({"trajectory": {"type": "paper_sim", "period_s": -2}}, (), "trajectory", "period_s"),
    ({"initial_pose": [0, 0, 1.6]}, (), "initial_pose", "6 finite numbers"),
    ({"controllers": {"a": {"law": "lqr"}}}, (), "controllers.a.law", "must be one of ncfs, ncfo, pid"),
    ({"controllers": {"a": {"law": "ncfs", "ncfs": 3}}}, (), "controllers.a.ncfs", "mapping of overrides"),
    ({"controllers": {}}, (), "controllers", "non-empty"),
    ({"controllers_config": ["controllers.yaml", "no_such_file.yaml"]}, (), "controllers_config", "no such file"),
])
def test_a_bad_field_is_refused_naming_the_file_and_the_key(tmp_path, edit, drop, key, problem):
    path = _write(tmp_path, edit, drop)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: {key}: "), str(err.value)
    assert problem in str(err.value)


def test_a_missing_file_or_name_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=f"{tmp_path / 'none.yaml'}: no such file"):
        load_scenario(tmp_path / "none.yaml")
    with pytest.raises(ScenarioError, match="no such file or name .*paper_sim"):
        load_scenario("no_such_scenario")


def test_not_yaml_or_not_a_mapping_is_refused(tmp_path):
    (tmp_path / "a.yaml").write_text("duration_s: [1,\n")
    with pytest.raises(ScenarioError, match=f"{tmp_path / 'a.yaml'}: not valid YAML"):
        load_scenario(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match=f"{tmp_path / 'b.yaml'}: the top level must be a mapping"):
        load_scenario(tmp_path / "b.yaml")


def test_the_parsed_scenario_is_typed_and_frozen():
    sc = load_scenario("paper_sim")
    assert sc.path == find_scenario("paper_sim") and sc.name == "paper_sim"
    assert sc.duration_s == 100.0 and sc.seed == 0 and sc.control_period_s == 0.002
    assert sc.plant.profile == "paper" and sc.disturbance.spec["onset_s"] == 60.0
    assert sc.variant("ncfs_paper_gains").law == "ncfs"
    assert sc.variant("ncfs_paper_gains").overrides["ncfs"]["switching_gain_m_s3"] == 1.2
    assert sc.controllers_config == (REPO / "config" / "controllers.yaml",)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration_s = 1.0
    with pytest.raises(TypeError):
        sc.trajectory.spec["period_s"] = 1.0
    with pytest.raises(TypeError):
        sc.variant("ncfs_paper_gains").overrides["ncfs"]["switching_gain_m_s3"] = 3.0
    with pytest.raises(ScenarioError, match="no variant 'lqr'"):
        sc.variant("lqr")
    # the trajectory section builds the same trajectory as its spec
    assert sc.trajectory.build().evaluate(1.0)[0].tolist() == \
        __import__("hexapod_kinematics").make_trajectory(sc.trajectory.as_dict()).evaluate(1.0)[0].tolist()


def test_to_dict_parses_back_to_the_same_scenario():
    for name in ("paper_sim", "paper_circle", "guo_rot"):
        sc = load_scenario(name)
        again = parse_scenario(sc.to_dict(), sc.path)
        assert again == sc


def test_a_mapping_without_a_file_names_the_scenario():
    data = load_scenario("paper_sim").to_dict()
    data["duration_s"] = 0
    with pytest.raises(ScenarioError, match=r"^scenario paper_sim: duration_s: must be > 0"):
        parse_scenario(data)


def test_one_environment_variable_moves_the_config(tmp_path, monkeypatch):
    monkeypatch.delenv(config.CONFIG_DIR_ENV, raising=False)
    assert config.config_dir() == REPO / "config"        # found from the source tree
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "mine.yaml").write_text(
        (REPO / "config" / "scenarios" / "paper_sim.yaml").read_text().replace("name: paper_sim", "name: mine"))
    (tmp_path / "controllers.yaml").write_text("pid: {}\n")
    monkeypatch.setenv(config.CONFIG_DIR_ENV, str(tmp_path))
    sc = load_scenario("mine")
    assert sc.name == "mine" and sc.controllers_config == (tmp_path / "controllers.yaml",)
    monkeypatch.setenv(config.CONFIG_DIR_ENV, str(tmp_path / "absent"))
    with pytest.raises(config.ConfigError, match="HEXAPOD_CONFIG_DIR"):
        config.config_dir()
