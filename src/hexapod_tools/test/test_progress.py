"""hexapod_tools.progress: a line per 10 % without a terminal, tqdm's bar on one, nothing quiet."""
from __future__ import annotations

import io

from hexapod_tools.progress import Progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_lines_at_each_tenth_only_once():
    out = io.StringIO()
    p = Progress(10.0, 'run', stream=out)
    for k in range(1, 1001):
        p.update(0.01 * k)
    p.update(10.0)                         # again at the end: no second 100 % line
    p.close()
    lines = out.getvalue().splitlines()
    assert [int(ln.split()[1]) for ln in lines] == list(range(10, 101, 10))
    assert lines[4].startswith('run:  50 % (5.0 of 10.0 sim s, ')


def test_a_jump_writes_the_tenth_it_reaches():
    out = io.StringIO()
    p = Progress(10.0, 'run', stream=out)
    p.update(3.5)
    p.update(12.0)                         # beyond the total: clipped
    assert [ln.split()[1] for ln in out.getvalue().splitlines()] == ['30', '100']


def test_quiet_writes_nothing():
    out = _Tty()
    p = Progress(10.0, 'run', quiet=True, stream=out)
    p.update(5.0)
    p.close()
    assert out.getvalue() == ''


def test_a_terminal_gets_the_live_bar():
    out = _Tty()
    p = Progress(10.0, 'run', stream=out)
    p.update(5.0)
    p.update(10.0)
    p.close()
    text = out.getvalue()
    assert '\r' in text and 'run: 100%' in text and '10.0/10.0 sim s' in text and 'left]' in text


def test_another_unit_and_a_new_label():
    out = io.StringIO()
    p = Progress(200, 'read a', stream=out, unit='messages', decimals=0)
    p.update(100)
    p.set_label('read b')
    p.update(200)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith('read a:  50 % (100 of 200 messages, ') and 'messages per wall s' in lines[0]
    assert lines[-1].startswith('read b: 100 % (200 of 200 messages, ')


def test_write_keeps_the_live_bar_whole():
    out = _Tty()
    p = Progress(10.0, 'run', stream=out)
    p.update(5.0)
    p.write('a note')
    p.update(10.0)
    p.close()
    text = out.getvalue()
    # the bar's line is blanked, the note takes it whole, the bar is drawn again below it
    assert '\ra note\n\rrun: ' in text
    assert text.index('a note') < text.index('run: 100%')


def test_write_prints_when_quiet_or_without_a_terminal():
    for quiet in (False, True):
        out = io.StringIO()
        p = Progress(10.0, 'run', quiet=quiet, stream=out)
        p.write('a note')
        assert out.getvalue() == 'a note\n'
