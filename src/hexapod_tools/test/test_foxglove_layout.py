"""config/foxglove_layout.json is the layout hexapod_tools.foxglove_layout builds, and shows what it says."""
from __future__ import annotations

import json
import pathlib

from hexapod_tools.foxglove_layout import LAYOUT_FILE, layout_json

CONFIG = pathlib.Path(__file__).resolve().parents[3] / 'config' / LAYOUT_FILE


def _panels(node):
    if node.get('type') == 'panel':
        yield node
    for item in node.get('items', []):
        yield from _panels(item['content'])


def test_the_config_file_is_the_generated_layout():
    assert CONFIG.read_text() == layout_json(), 'regenerate: python -m hexapod_tools.foxglove_layout'


def test_layout_panels_and_paths():
    data = json.loads(CONFIG.read_text())
    panels = list(_panels(data['content']))
    assert [p['panelType'] for p in panels] == ['ThreeDee', 'Plot', 'Plot', 'Plot']
    three_d = panels[0]['config']
    assert three_d['followTf'] == 'base'
    assert {t for t, s in three_d['topics'].items() if s['visible']} == {'/hexapod/markers', '/hexapod/scene'}
    paths = [[s['value'] for s in p['config']['paths']] for p in panels[1:]]
    assert paths[0] == [f'/hexapod/controller/status.tracking_error_m[{i}]' for i in range(6)]
    assert paths[1] == [f'/hexapod/valve_command.input[{i}]' for i in range(6)]
    assert paths[2] == ([f'/hexapod/leg_state.cap_pressure_pa[{i}]' for i in range(6)]
                        + [f'/hexapod/leg_state.rod_pressure_pa[{i}]' for i in range(6)])
