"""The compiled kernels against the same kernels interpreted (NUMBA_DISABLE_JIT=1).

A short closed loop of paper_sim (plant, kinematics and controller all on kernels) runs
once in a subprocess with the JIT disabled and once here compiled; fastmath is off, so
the two differ only by the round-off of the math library's transcendental functions.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hexapod_tools.simulate import load_scenario, run_scenario

DURATION_S = 0.2
LAWS = ("ncfs", "ncfo", "pid")
FIELDS = ("valve_input", "stroke_true_m", "sliding_variable")

_CHILD = """
import json, sys
import numba
assert numba.config.DISABLE_JIT
from hexapod_tools.simulate import load_scenario, run_scenario
out = {}
for law in sys.argv[2].split(","):
    rec, _ = run_scenario(load_scenario("paper_sim"), law, duration_s=float(sys.argv[1]))
    out[law] = {f: getattr(rec, f).tolist() for f in %r}
    out[law]["theta_hat"] = rec.theta_hat.tolist()
print(json.dumps(out))
""" % (FIELDS,)


@pytest.fixture(scope="module")
def interpreted():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    res = subprocess.run([sys.executable, "-c", _CHILD, str(DURATION_S), ",".join(LAWS)], env=env,
                         capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("law", LAWS)
def test_compiled_closed_loop_matches_interpreted(interpreted, law):
    """u, the true strokes, s and theta_hat of the compiled run equal the interpreted
    run's to 1e-9 relative (of each signal's peak)."""
    rec, _ = run_scenario(load_scenario("paper_sim"), law, duration_s=DURATION_S)
    ref = interpreted[law]
    assert len(ref["valve_input"]) == len(rec.t_s) > 10
    for f in FIELDS + ("theta_hat",):
        a, b = np.asarray(getattr(rec, f)), np.asarray(ref[f])
        scale = max(float(np.max(np.abs(b))), 1e-300)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale, err_msg=f"{law}.{f}")
    assert np.max(np.abs(rec.valve_input)) > 1e-3        # the loop did something
