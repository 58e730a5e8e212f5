"""hexapod_ros.counts: match lists, what a node published, and the sums of run_info's entries."""
from __future__ import annotations

import pytest

from hexapod_ros.counts import PUBLISHED_PREFIX, PublishCounts, parse_counts, published_counts


def test_parse_counts():
    assert parse_counts(['/a:2', '', ' /b/c:0 ']) == {'/a': 2, '/b/c': 0}
    for bad in ('a:1', '/a', '/a:x', '/a:-1'):
        with pytest.raises(ValueError, match='expected "/topic:count"'):
            parse_counts([bad])


def test_publish_counts_per_topic_and_as_a_run_info_entry():
    c = PublishCounts()
    for topic in ['/a', '/b', '/a', '/a']:
        c.add(topic)
    snap = c.snapshot()
    assert snap == {'/a': 3, '/b': 1}
    c.add('/b')
    assert snap == {'/a': 3, '/b': 1}          # a copy
    assert c.run_info('plant_node') == {PUBLISHED_PREFIX + 'plant_node': {'/a': 3, '/b': 2}}


def test_published_counts_sums_the_writers_and_ignores_other_keys():
    info = {'scenario': 's', 'published_by_plant_node': {'/a': 3, '/b': 2},
            'published_by_controller_node': {'/a': 1, '/c': 0}}
    assert published_counts(info) == {'/a': 4, '/b': 2, '/c': 0}
    assert published_counts({'scenario': 's'}) is None
    assert published_counts({'published_by_x': {}}) == {}


@pytest.mark.parametrize('entry', [[1], {'/a': -1}, {'/a': 1.5}, {'/a': True}, {'/a': '3'}])
def test_published_counts_refuses_malformed_entries(entry):
    with pytest.raises(ValueError, match='published_by_x'):
        published_counts({'published_by_x': entry})


def test_writers_ended_once_each_named_writer_stated_its_counts():
    from hexapod_ros.counts import WritersEnded

    w = WritersEnded(['plant_node', '', 'controller_node', 'plant_node'])
    assert w.names == ('plant_node', 'controller_node') and not w.all_ended
    assert not w.on_run_info('{"scenario": "s", "controller": "ncfs"}')     # a start message
    assert not w.on_run_info('not json') and not w.on_run_info('[1, 2]')
    assert w.on_run_info('{"published_by_plant_node": {"/a": 3}}')
    assert not w.on_run_info('{"published_by_plant_node": {"/a": 3}}')      # already ended
    assert not w.on_run_info('{"published_by_trajectory_node": {}}')        # not one of them
    assert w.waiting_for == ['controller_node'] and not w.all_ended
    assert w.on_run_info('{"published_by_controller_node": {}}') and w.all_ended
    assert not WritersEnded(['']).all_ended                                  # none named: never
    with pytest.raises(ValueError, match="'/ns/plant_node': a node name"):
        WritersEnded(['/ns/plant_node'])


def test_sequence_gaps_counts_only_what_was_skipped():
    from hexapod_ros.counts import SequenceGaps

    g = SequenceGaps()
    assert [g.add(s) for s in (5, 6, 7, 10, 10, 8, 11, 20)] == [0, 0, 0, 2, 0, 0, 0, 8]
