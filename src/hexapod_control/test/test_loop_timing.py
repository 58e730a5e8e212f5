"""LoopTimer / RollingStats (ROS-free) and the parameter flattening of the node."""
import math
import pathlib

import pytest

from hexapod_control import load_controller_config
from hexapod_control.loop_timing import LoopTimer, RollingStats
from hexapod_control.node_config import (SECTIONS, build_section, flatten, parameter_range, unflatten)

CONFIG = pathlib.Path(__file__).resolve().parents[3] / 'config' / 'controllers.yaml'


def test_period_compute_overruns():
    t = LoopTimer(0.002)
    starts = [0.0, 0.002, 0.004, 0.0072, 0.0092, 0.0112]   # period 3.2 ms at step 3 (> 1.5 x)
    computes = [1e-4, 1e-4, 2.5e-3, 1e-4, 1e-4, 1e-4]      # compute > nominal at step 2
    res = []
    for s, c in zip(starts, computes):
        t.start(s)
        res.append(t.stop(s + c))
    assert math.isnan(res[0].period_s)
    assert res[1].period_s == pytest.approx(0.002)
    assert [r.overrun for r in res] == [False, False, True, True, False, False]
    assert t.overruns == 2 and t.steps == 6
    assert t.period.percentile(50) == pytest.approx(0.002)
    assert t.period.max() == pytest.approx(0.0032)
    s = t.summary()
    assert s['overruns'] == '2' and float(s['period_max_ms']) == pytest.approx(3.2)


def test_lockstep_counts_compute_overruns_only():
    t = LoopTimer(0.002, period_overruns=False)
    for s in (0.0, 0.01, 0.02):
        t.start(s)
        t.stop(s + 1e-4)
    assert t.overruns == 0
    t.start(0.03)
    assert t.stop(0.03 + 0.003).overrun


def test_rolling_percentiles():
    r = RollingStats(window=100)
    assert math.isnan(r.percentile(50))
    for v in range(1, 201):
        r.add(v)
    assert len(r) == 100 and r.count == 200
    assert r.percentile(50) == 150 and r.percentile(99) == 199 and r.max() == 200
    with pytest.raises(ValueError):
        RollingStats(0)
    with pytest.raises(ValueError):
        LoopTimer(0.0)


def test_flatten_roundtrip_and_named_errors():
    cfg = load_controller_config(CONFIG)
    for section in SECTIONS:
        flat = flatten(getattr(cfg, section))
        assert all(v is None or isinstance(v, (float, bool, str, list)) for v in flat.values())
        assert flatten(build_section(section, flat)) == flat
    flat = flatten(cfg.ncfs)
    assert 'adaptation.theta_min' in flat and len(flat['adaptation.theta_min']) == 4
    with pytest.raises(ValueError, match=r'^ncfs\.lambda_1_s must be > 0'):
        build_section('ncfs', {**flat, 'lambda_1_s': 0.0})
    with pytest.raises(ValueError, match=r'^ncfo\.adaptation\.theta_min'):
        build_section('ncfo', {**flat, 'adaptation.theta_min': [6e7, 0.0, 0.03, 1.5]})
    with pytest.raises(ValueError, match=r'^pid\.anti_windup'):
        build_section('pid', {**flatten(cfg.pid), 'anti_windup': 'clamp'})
    assert unflatten({'a.b': 1, 'a.c': [1.0], 'd': 'x'}) == {'a': {'b': 1, 'c': [1.0]}, 'd': 'x'}


def test_ranges_contain_defaults():
    assert parameter_range('lambda_1_s', 20.0) == (0.0, 1000.0)
    assert parameter_range('kp_v_per_m', 5e6) == (0.0, 5e6)     # tuned value outside: widened
    assert parameter_range('adaptation.theta_min', [1.0]) is None
    assert parameter_range('derivative_on', 'error') is None
