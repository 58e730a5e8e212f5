"""docs/DESIGN.md's topic table agrees with the code: every topic of hexapod_ros.topics
is in it and nothing else, and each node publishes the type the table names."""
from __future__ import annotations

import re

from hexapod_testing import REPO


def _table() -> dict[str, str]:
    """topic -> 'package/Type' for every row of DESIGN.md's topic table (a row may name
    several topics, each in backticks)."""
    text = (REPO / 'docs' / 'DESIGN.md').read_text()
    section = text.split('## Topics', 1)[1].split('\n## ', 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) < 2 or not cells[0].startswith('`'):
            continue
        for topic in re.findall(r'`([^`]+)`', cells[0]):
            rows[topic] = cells[1].split()[0]
    return rows


def _published() -> dict[str, str]:
    """topic -> message type name as the nodes create their publishers
    (``create_publisher(Type, topics.NAME, ...)``)."""
    from hexapod_ros import topics

    found = {}
    for f in REPO.glob('src/*/*/*.py'):
        for typ, name in re.findall(r'create_publisher\((\w+), topics\.(\w+)', f.read_text()):
            found[getattr(topics, name)] = typ
    return found


def test_every_topic_in_the_code_is_in_the_table_and_no_other():
    from hexapod_ros import topics

    names = {v for k, v in vars(topics).items() if k.isupper()}
    table = _table()
    assert set(table) == names, (f'only in DESIGN.md: {sorted(set(table) - names)}; '
                                 f'only in hexapod_ros.topics: {sorted(names - set(table))}')


def test_the_table_names_the_type_each_node_publishes():
    table, published = _table(), _published()
    assert len(published) >= 8, published          # the per-step topics at least
    wrong = {t: (table.get(t), typ) for t, typ in published.items()
             if table.get(t, '').rsplit('/', 1)[-1] != typ}
    assert not wrong, f'DESIGN.md type vs the code: {wrong}'
