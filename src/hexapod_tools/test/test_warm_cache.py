"""The kernel cache: warming compiles everything the loops use; the cache key follows the source."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from hexapod_kinematics import jit
from hexapod_tools import warm_cache

# After warm_all(), closed loops of every controller, both plant profiles, every disturbance,
# delayed commands, the controller's re-entry path and the kinematics node's reference/FK
# path must compile nothing.
_LOOPS = r'''
import json
import numpy as np
from hexapod_kinematics import jit
from hexapod_tools.warm_cache import warm_all
warm_all()
before = jit.compiled_signatures()
import hexapod_kinematics as hk
from hexapod_tools.simulate import load_scenario, run_scenario
from hexapod_kinematics.reference import LegReferenceGenerator, PoseEstimator
sc = load_scenario("paper_sim")
for ctl in ("ncfs", "ncfo", "pid"):
    run_scenario(sc, ctl, duration_s=0.05)
    run_scenario(sc, ctl, duration_s=0.05, command_delay_s=0.0007, compensate_delay=True)
for profile in ("paper", "realistic"):
    for dist in ("none", "paper", "payload_step", "random"):
        s = dict(sc.to_dict(), plant={"profile": profile}, disturbance={"kind": dist, "onset_s": 0.0, "t0_s": 0.0,
                                                              "mass_kg": 50.0, "std_n": 100.0})
        run_scenario(s, "ncfs", duration_s=0.02)
from hexapod_control import LegReference
from hexapod_control.reentry import ReentryPath   # the controller's first resume after a safe state
path = ReentryPath()
path.start(0.0, np.full(6, 0.26), LegReference(np.full(6, 0.25), np.full(6, 0.1), np.zeros(6), np.zeros(6)))
path.apply(0.01, LegReference.hold(np.full(6, 0.25)))
g = hk.Geometry()
traj = hk.make_trajectory({"type": "paper_sim"})
gen, est = LegReferenceGenerator(g), PoseEstimator(g)
for k in range(20):
    r = gen.update(*traj.evaluate(0.002 * k))
    est.update(r.stroke_m)
after = jit.compiled_signatures()
print(json.dumps({"before": before, "after": after}))
'''


def _run(code: str, env=None) -> dict:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900,
                       env=env or os.environ)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(jit.JIT_DISABLED, reason="counts compiled signatures")
def test_nothing_compiles_after_warm_up():
    out = _run(_LOOPS)
    before, after = out["before"], out["after"]
    assert sum(before.values()) > 10          # the warm-up did compile or load the kernels
    grown = {k: (before.get(k, 0), n) for k, n in after.items() if n != before.get(k, 0)}
    assert not grown, f"compiled inside a loop after warm-up: {grown}"


def test_cache_key_follows_every_kernel_source(tmp_path, monkeypatch):
    """A change to any kernel module (not only the one defining a function) moves the cache."""
    files = {}
    for package, module in jit.KERNEL_MODULES:
        f = tmp_path / f"{package}.{module}.py"
        f.write_text(f"# {package}.{module}\n")
        files[(package, module)] = f
    monkeypatch.setattr(jit, "_module_file", lambda p, m: files[(p, m)])
    h0 = jit.kernel_source_hash()
    assert jit.kernel_source_hash() == h0
    for key, f in files.items():
        f.write_text(f.read_text() + "x = 1\n")
        h1 = jit.kernel_source_hash()
        assert h1 != h0, key
        h0 = h1


def test_prune_keeps_the_current_and_young_caches(tmp_path):
    cur = tmp_path / ("a" * 16)
    young, old, other = tmp_path / ("b" * 16), tmp_path / ("c" * 16), tmp_path / "not-a-cache"
    for d in (cur, young, old, other):
        d.mkdir()
        (d / warm_cache.MARKER).write_text("{}\n")
    stale = time.time() - 2 * 3600
    os.utime(old / warm_cache.MARKER, (stale, stale))
    os.utime(cur / warm_cache.MARKER, (stale, stale))
    assert warm_cache.prune_stale(cur) == [old.name]
    assert cur.is_dir() and young.is_dir() and other.is_dir() and not old.exists()


def test_warm_cache_if_needed_is_a_no_op_when_warm(tmp_path, monkeypatch, capsys):
    """The first run warms and marks the cache directory; --if-needed then returns at once."""
    calls = []
    monkeypatch.setattr(warm_cache, "warm_all", lambda: calls.append(1) or
                        {"kinematics": 0.1, "plant": 0.2, "control": 0.3, "total": 0.6})
    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path / ("d" * 16))
    assert warm_cache.main(["--if-needed"]) == 0
    assert calls == [1] and (tmp_path / ("d" * 16) / warm_cache.MARKER).exists()
    assert "compiled or loaded in 0.6 s" in capsys.readouterr().out
    assert warm_cache.main(["--if-needed"]) == 0
    assert calls == [1] and "already cached" in capsys.readouterr().out
    assert warm_cache.main([]) == 0 and calls == [1, 1]      # without the flag it warms again
