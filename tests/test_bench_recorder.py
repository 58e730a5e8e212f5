"""scripts/bench_recorder.py runs and prints one JSON line (figures not asserted: timing)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hexapod_testing import REPO

pytestmark = [pytest.mark.dds, pytest.mark.system, pytest.mark.realtime]


def test_bench_recorder_runs_and_loses_nothing(ros_env, ros_domain_id):
    out = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bench_recorder.py'), '--seconds', '0.5',
                          '--domain', str(ros_domain_id)], env=ros_env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1
    result = json.loads(lines[0])
    for key in ('recorder', 'baseline_single_threaded'):
        r = result[key]
        assert r['published'] == 250 * 7 and r['recorded'] == r['published'], r
        assert r['cpu_s'] > 0.0 and r['cpu_us_per_message'] > 0.0
    assert result['recorder']['executor'] == 'events'
    assert result['baseline_single_threaded']['executor'] == 'single'


def test_bench_recorder_refuses_a_bad_duration():
    out = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bench_recorder.py'), '--seconds', '0'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and '--seconds must be in [0.5, 600]' in out.stderr
