"""A scenario's controller variants as ControllerConfig: the files layered, the variant's
overrides, errors naming the file and key, and the controller node's start config."""
from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import pytest
import yaml

from hexapod_control.params import load_controller_config
from hexapod_control.scenario import controller_configs, node_config
from hexapod_kinematics.scenario import ScenarioError, load_scenario, parse_scenario

REPO = pathlib.Path(__file__).resolve().parents[3]


def _same(a, b) -> bool:
    """Parameter dataclasses equal field by field (some fields are arrays)."""
    da, db = dataclasses.asdict(a), dataclasses.asdict(b)
    flat_a, flat_b = _flat(da), _flat(db)
    return flat_a.keys() == flat_b.keys() and all(np.array_equal(flat_a[k], flat_b[k]) for k in flat_a)


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out


def test_variants_override_the_file_entry_by_entry():
    sc = load_scenario("paper_sim")
    base = load_controller_config(REPO / "config" / "controllers.yaml")
    configs = controller_configs(sc)
    law, paper = configs["ncfs_paper_gains"]
    assert law == "ncfs"
    assert paper.ncfs.switching_gain_m_s3 == 1.2 and paper.ncfs.boundary_layer_m_s2 == 0.1
    assert paper.ncfs.lambda_1_s == base.ncfs.lambda_1_s         # not overridden: the file's
    assert _same(configs["pid"][1], base)


def test_later_files_win_section_by_section(tmp_path):
    (tmp_path / "over.yaml").write_text("pid: {kp_v_per_m: 123.0}\n")
    data = load_scenario("paper_sim").to_dict()
    data["controllers_config"] = ["controllers.yaml", str(tmp_path / "over.yaml")]
    configs = controller_configs(parse_scenario(data))
    base = load_controller_config(REPO / "config" / "controllers.yaml")
    assert configs["pid"][1].pid.kp_v_per_m == 123.0
    assert configs["pid"][1].pid.ki_v_per_m_s == base.pid.ki_v_per_m_s
    assert _same(configs["ncfs"][1].ncfs, base.ncfs)


def test_a_bad_entry_in_a_controllers_file_names_that_file(tmp_path):
    bad = tmp_path / "bad_controllers.yaml"
    bad.write_text(yaml.safe_dump({"pid": {"kp_v_per_m": -1.0}}))
    data = load_scenario("paper_sim").to_dict()
    data["controllers_config"] = ["controllers.yaml", str(bad)]
    with pytest.raises(ScenarioError, match=rf"^{bad}: pid\.kp_v_per_m"):
        controller_configs(parse_scenario(data))


@pytest.mark.parametrize("variant, key", [
    ({"law": "ncfs", "lqr": {}}, "controllers.v.lqr: unknown key"),
    ({"law": "ncfs", "ncfs": {"switching_gain_m_s3": -1}}, "controllers.v.ncfs.switching_gain_m_s3"),
    ({"law": "pid", "pid": {"warp": 1}}, "controllers.v.pid.warp"),
])
def test_a_bad_variant_names_the_scenario_and_the_key(tmp_path, variant, key):
    data = load_scenario("paper_sim").to_dict()
    data["controllers"] = {"v": variant}
    path = tmp_path / "s.yaml"
    with pytest.raises(ScenarioError, match=rf"^{path}: {key}"):
        controller_configs(parse_scenario(data, path))


def test_the_node_config_takes_the_variant_for_its_mode_and_the_others_from_their_namesakes():
    sc = load_scenario("paper_sim")
    configs = controller_configs(sc)
    cfg = node_config(sc, "ncfs_paper_gains", "ncfs", 0.002)
    assert _same(cfg.ncfs, configs["ncfs_paper_gains"][1].ncfs)
    assert _same(cfg.ncfo, configs["ncfo"][1].ncfo) and _same(cfg.pid, configs["pid"][1].pid)
    assert not _same(cfg.ncfs, configs["ncfs"][1].ncfs)
    with pytest.raises(ScenarioError, match="controllers.ncfs_paper_gains.law: is ncfs, but the node's mode is pid"):
        node_config(sc, "ncfs_paper_gains", "pid", 0.002)
    with pytest.raises(ScenarioError, match="no variant 'lqr'"):
        node_config(sc, "lqr", "ncfs", 0.002)
    with pytest.raises(ScenarioError, match="control_period_s: 0.002 s, but the node runs at 0.001 s"):
        node_config(sc, "ncfs", "ncfs", 0.001)
