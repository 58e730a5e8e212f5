"""hexapod_ros.writers: the binding parameter resolves like a ROS node name; only the
bound writer is accepted, '' accepts any."""
from __future__ import annotations

import pytest

from hexapod_ros.writers import accepts, resolve_writer


@pytest.mark.parametrize('name, namespace, fqn', [
    ('controller_node', '/', '/controller_node'),
    ('controller_node', '/rig1', '/rig1/controller_node'),
    ('controller_node', '/rig1/', '/rig1/controller_node'),
    ('/other/controller_node', '/rig1', '/other/controller_node'),
    (' controller_node ', '/', '/controller_node'),
    ('', '/rig1', ''),
])
def test_resolve_writer(name, namespace, fqn):
    assert resolve_writer(name, namespace) == fqn


def test_only_the_bound_writer_is_accepted():
    assert accepts('/controller_node', '/controller_node')
    assert not accepts('/controller_node', '')                     # ros2 topic pub
    assert not accepts('/controller_node', '/rig1/controller_node')
    assert not accepts('/controller_node', '/controller_node2')
    assert accepts('', '') and accepts('', '/anyone')             # unbound: any writer
