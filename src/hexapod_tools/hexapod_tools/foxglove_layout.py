"""The Foxglove layout of ``config/foxglove_layout.json``, built with the SDK's layout types.

A 3D panel (frame ``base``) showing ``/hexapod/markers`` (a bag or the ROS graph) and
``/hexapod/scene`` (the live server, :mod:`hexapod_tools.live_view`), beside three plots
of the six legs: tracking errors (``/hexapod/controller/status.tracking_error_m``), valve
inputs (``/hexapod/valve_command.input``) and cap/rod pressures
(``/hexapod/leg_state.cap_pressure_pa``, ``rod_pressure_pa``). The live server's JSON
objects use the messages' field names, so one layout serves both.

``python -m hexapod_tools.foxglove_layout [PATH]`` writes it (default the config file).
"""
from __future__ import annotations

import json
import pathlib
import sys

__all__ = ['LAYOUT_FILE', 'layout', 'layout_json']

LAYOUT_FILE = 'foxglove_layout.json'


def _plot(title: str, paths: list[tuple[str, str]]):
    import foxglove.layouts as fl
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=value, label=label) for value, label in paths], show_legend=True))


def layout():
    """The layout (``foxglove.layouts.Layout``)."""
    import foxglove.layouts as fl

    legs = range(6)
    three_d = fl.ThreeDeePanel(title='platform (legs by force: blue -10 kN, white 0, red +10 kN)',
                               config=fl.ThreeDeeConfig(follow_tf='base', topics={
                                   '/hexapod/markers': fl.BaseRendererRosMarkerTopicSettings(visible=True),
                                   '/hexapod/scene': fl.BaseRendererSceneUpdateTopicSettings(visible=True)}))
    plots = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=_plot('leg tracking errors (m)', [
            (f'/hexapod/controller/status.tracking_error_m[{i}]', f'leg {i + 1}') for i in legs])),
        fl.SplitItem(content=_plot('valve inputs (V)', [
            (f'/hexapod/valve_command.input[{i}]', f'leg {i + 1}') for i in legs])),
        fl.SplitItem(content=_plot('pressures (Pa)', [
            (f'/hexapod/leg_state.{side}_pressure_pa[{i}]', f'{side} {i + 1}')
            for side in ('cap', 'rod') for i in legs])),
    ])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=2, content=plots)]))


def layout_json() -> str:
    """The layout as the file holds it: indented JSON and a final newline."""
    return json.dumps(json.loads(layout().to_json()), indent=2) + '\n'


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv:
        path = pathlib.Path(argv[0])
    else:
        from hexapod_kinematics.config import config_dir
        path = config_dir() / LAYOUT_FILE
    path.write_text(layout_json())
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
