"""kinematics_demo: leg lengths along the paper's reference trajectory (eq. 42).

Prints, once per second of trajectory time, the desired pose and the six leg
lengths, strokes and stroke velocities from the exact (Taylor-mode) inverse
kinematics, then the forward-kinematics round trip error over the whole run at
500 Hz. No ROS needed.

    kinematics_demo [--trajectory paper_sim|circle|rot_x|hold] [--duration 16]
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from .geometry import Geometry
from .reference import LegReferenceGenerator, PoseEstimator
from .trajectories import TRAJECTORY_TYPES, make_trajectory


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--trajectory', default='paper_sim',
                    choices=[t for t in TRAJECTORY_TYPES if t != 'sum_of_sines'])
    ap.add_argument('--duration', type=float, default=16.0, help='seconds of trajectory')
    ap.add_argument('--ramp', type=float, default=0.0, help='start-up ramp (s)')
    args = ap.parse_args(argv)
    if not (math.isfinite(args.duration) and args.duration > 0):
        ap.error('--duration must be a positive number of seconds')
    geom = Geometry()
    traj = make_trajectory({'type': args.trajectory, 'ramp_s': args.ramp})
    refgen = LegReferenceGenerator(geom, stroke_margin_m=0.0)
    fk = PoseEstimator(geom, tol_m=1e-12)
    print(f'# geometry: base r = {geom.base_radius_m} m, platform r = {geom.platform_radius_m} m, '
          f'q0 = {geom.q0_m:.4f} m, stroke L = {geom.stroke_m} m, neutral leg length '
          f'{geom.neutral_leg_length_m:.4f} m')
    print(f'# trajectory {args.trajectory}: leg lengths q (m) and stroke velocities (mm/s)')
    print(f'{"t_s":>5} {"x_mm":>7} {"y_mm":>7} {"psi_deg":>7} | ' +
          ' '.join(f'{"q" + str(i + 1):>7}' for i in range(6)) + ' | ' +
          ' '.join(f'{"v" + str(i + 1):>6}' for i in range(6)))
    dt = 0.002
    n = int(round(args.duration / dt))
    worst_fk = 0.0
    worst_iter = 0
    for k in range(n + 1):
        t = k * dt
        X, Xd, Xdd, Xddd = traj.evaluate(t)
        ref = refgen.update(X, Xd, Xdd, Xddd)
        if not ref.accepted:
            print(f'{t:5.2f} refused: {ref.reason}', file=sys.stderr)
            return 1
        res = fk.update(ref.stroke_m)
        if not res.success:
            print(f'{t:5.2f} forward kinematics failed: {res.message}', file=sys.stderr)
            return 1
        worst_fk = max(worst_fk, float(np.max(np.abs(res.pose - X))))
        worst_iter = max(worst_iter, res.iterations)
        if k % 500 == 0:
            print(f'{t:5.1f} {X[0] * 1e3:7.2f} {X[1] * 1e3:7.2f} {math.degrees(X[3]):7.3f} | ' +
                  ' '.join(f'{q:7.4f}' for q in ref.length_m) + ' | ' +
                  ' '.join(f'{v * 1e3:6.1f}' for v in ref.velocity_m_s))
    print(f'# {n + 1} steps at 500 Hz: forward kinematics recovers the pose to '
          f'{worst_fk:.2e} (m/rad), at most {worst_iter} Newton iterations')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
