"""The kernels interpreted (``NUMBA_DISABLE_JIT=1``, in a subprocess) give the compiled
results to round-off: the compiled code is the Python source, nothing else."""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np

import hexapod_kinematics as hk

# A short computation through the public API: IK, J, Taylor derivatives, FK (stateless
# and stateful, cold and warm), M, V X' + G, inverse dynamics, a ramped reference and its
# leg references (one step and a stream). Prints one JSON line.
SCRIPT = r"""
import json, sys
import numpy as np
import hexapod_kinematics as hk
from hexapod_kinematics.jit import JIT_DISABLED
from hexapod_kinematics.reference import LegReferenceGenerator
G, P = hk.Geometry(), hk.PlatformInertia()
X = np.array([0.03, -0.02, 1.63, 0.04, -0.05, 0.06])
Xd = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.2])
Xdd = np.array([0.5, 0.2, -0.3, 1.0, -0.7, 0.4])
Xddd = np.array([2.0, -1.0, 0.5, -3.0, 1.5, 2.5])
q = hk.inverse_kinematics(G, X)
r = hk.forward_kinematics(G, q, G.neutral_pose)
s = hk.ForwardKinematicsSolver(G)
r1 = s.solve(q, X + 1e-4)
r2 = s.solve(hk.inverse_kinematics(G, X + 2e-4), r1.pose)
traj = hk.make_trajectory({"type": "paper_sim", "ramp_s": 2.0})
ref = LegReferenceGenerator(G).update(*traj.evaluate(0.7))
out = {
    "jit_disabled": JIT_DISABLED,
    "q": q.tolist(), "J": hk.leg_jacobian(G, X).tolist(),
    "derivs": [a.tolist() for a in hk.leg_derivatives(G, X, Xd, Xdd, Xddd)],
    "jdot": [a.tolist() for a in hk.leg_jdot_xdot(G, X, Xd)],
    "fk": [r.pose.tolist(), r.iterations, r.success],
    "fk_stateful": [r1.pose.tolist(), r2.pose.tolist(), r1.iterations, r2.iterations, s.last_factorizations],
    "M": P.mass_matrix(X).tolist(), "bias": P.bias_force(X, Xd).tolist(),
    "tau": P.inverse_dynamics(X, Xd, Xdd).tolist(),
    "traj": [a.tolist() for a in traj.evaluate(0.7)],
    "traj_many": traj.evaluate_many([0.0, 0.7, 2.5]).tolist(),
    "ref": [getattr(ref, f).tolist() for f in ("length_m", "stroke_m", "velocity_m_s", "jerk_m_s3")],
    "ref_many": LegReferenceGenerator(G).update_many(traj.evaluate_many([0.0, 0.7, 2.5]))[0].tolist(),
}
print(json.dumps(out))
"""


def _run(disable_jit: bool) -> dict:
    env = dict(os.environ)
    env["NUMBA_DISABLE_JIT"] = "1" if disable_jit else "0"
    pkg = str(pathlib.Path(hk.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = pkg + os.pathsep + env.get("PYTHONPATH", "")
    p = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_interpreted_kernels_match_compiled():
    interp = _run(True)
    comp = _run(False)
    assert interp.pop("jit_disabled") is True and comp.pop("jit_disabled") is False
    for key in comp:
        a, b = comp[key], interp[key]
        if key in ("fk", "fk_stateful"):
            # iteration counts and flags equal; poses to round-off
            assert [v for v in a if not isinstance(v, list)] == [v for v in b if not isinstance(v, list)], key
            a = [v for v in a if isinstance(v, list)]
            b = [v for v in b if isinstance(v, list)]
        a, b = np.array(a, dtype=float), np.array(b, dtype=float)
        # 1e-12 relative to the quantity's scale (forces are ~5e3 N)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, np.abs(a).max()), err_msg=key)
