"""The animation's frames draw the scene of the record's step; the report writes the GIF from a bag."""
from __future__ import annotations

import numpy as np

from hexapod_kinematics import Geometry, rotation_matrix
from hexapod_tools.animation import PlatformFrame, frame_steps, write_animation, write_summary_figure
from hexapod_tools.scene import force_color

GEOM = Geometry()


def test_frame_steps_spread_over_the_run():
    assert frame_steps(1001, 5).tolist() == [0, 250, 500, 750, 1000]
    assert frame_steps(3, 60).tolist() == [0, 1, 2]


def test_a_frame_draws_the_true_legs_coloured_by_force_and_the_error_cursor(record_factory):
    rec = record_factory(n=50, seed=4)
    frame = PlatformFrame(rec, GEOM, f_max_n=1e4)
    k = 17
    frame.draw(k)
    X = rec.pose_true[k]
    upper = X[:3] + GEOM.platform_joints_m @ rotation_matrix(X[3:]).T
    colours = force_color(rec.load_force_n[k], 1e4)
    for i, line in enumerate(frame.legs):
        xs, ys, zs = line.get_data_3d()
        np.testing.assert_allclose(np.stack([xs, ys, zs], axis=1), [GEOM.base_joints_m[i], upper[i]],
                                   rtol=0, atol=1e-12)
        assert line.get_color() == tuple(colours[i])
    gx, gy, gz = frame.ghost_line.get_data_3d()
    Xd = rec.pose_desired[k]
    ghost = Xd[:3] + GEOM.platform_joints_m @ rotation_matrix(Xd[3:]).T
    np.testing.assert_allclose(np.stack([gx, gy, gz], axis=1)[:6], ghost, rtol=0, atol=1e-12)
    assert list(frame.cursor.get_xdata()) == [rec.t_s[k], rec.t_s[k]]


def test_gif_and_summary_figure(tmp_path, record_factory):
    from PIL import Image

    rec = record_factory(n=200, seed=5)
    gif = write_animation(rec, tmp_path / 'a.gif', geom=GEOM, max_frames=7, dpi=30)
    with Image.open(gif) as im:
        assert im.format == 'GIF' and im.n_frames == 7 and im.size == (150, 180)
    png = write_summary_figure(rec, tmp_path / 'a.png', geom=GEOM, dpi=30)
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_report_animates_a_bag(tmp_path, record_factory):
    from PIL import Image

    from hexapod_tools.record_bag import write_record_bag
    from hexapod_tools.report import main

    rec = record_factory(n=300, seed=6, onset=None)
    write_record_bag(rec, tmp_path / 'bag')
    assert main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'), '--animation', '--quiet']) == 0
    with Image.open(tmp_path / 'out' / 'platform.gif') as im:
        assert im.n_frames == 60
    assert (tmp_path / 'out' / 'platform.png').stat().st_size > 5000
