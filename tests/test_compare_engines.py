"""scripts/compare_engines.py skips an engine that does not import, with a message, and
still prints its one JSON line. (Its full run starts three clusters per engine, some
30 s here even with ``--task sleep``: not for the suite; docs/DESIGN.md has its figures.)"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

from hexapod_testing import REPO


@pytest.mark.skipif(importlib.util.find_spec("ray") is not None, reason="ray is importable here")
def test_an_engine_that_does_not_import_is_skipped_with_a_message():
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "compare_engines.py"), "--engines", "ray"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1, out.stdout
    result = json.loads(lines[0])
    assert result["benchmark"] == "engines" and result["cpus"] >= 1
    assert result["ray"]["skipped"].startswith("not importable")
    assert "skipping ray" in out.stderr
