"""The live server's binding rule and its JSON objects (no server started but on loopback)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from hexapod_tools.live_view import check_bind_host, leg_state_json, valve_command_json


@pytest.mark.parametrize('host', ['127.0.0.1', '127.0.0.2', '::1', 'localhost', ' 127.0.0.1 '])
def test_loopback_addresses_are_accepted(host):
    assert check_bind_host(host) == host.strip()


@pytest.mark.parametrize('host', ['0.0.0.0', '::', '192.168.1.20', '10.0.0.1'])
def test_other_addresses_only_when_asked(host):
    with pytest.raises(ValueError, match=f"foxglove host '{host}' is not a loopback address"):
        check_bind_host(host)
    assert check_bind_host(host, allow_remote=True) == host


def test_a_name_other_than_localhost_is_refused():
    with pytest.raises(ValueError, match="'example.org': not an IP address"):
        check_bind_host('example.org', allow_remote=True)


def test_json_objects_round_trip_exactly():
    x = np.array([0.1, 0.2, 1 / 3, 1e-17, -2.5, 7.0])
    obj = leg_state_json(7, 14_000_000, x, x * 1e7, -x, x * 1e4)
    assert json.loads(json.dumps(obj)) == obj
    assert obj['stroke_m'] == x.tolist() and obj['sequence'] == 7
    assert valve_command_json(3, 6, x, 'pid') == {'sequence': 3, 'stamp_ns': 6, 'input': x.tolist(),
                                                  'controller': 'pid'}
