"""The runner's early signals (no node started, no ROS)."""
from __future__ import annotations

import signal
import weakref

from hexapod_bringup import graph


def _interrupt_where_python_ignores_it(_path):
    """A Ctrl-C whose KeyboardInterrupt is raised inside a weakref callback, where CPython
    prints "Exception ignored" and goes on (as in importlib's module-lock callback)."""
    class Probe:
        pass
    probe = Probe()
    ref = weakref.ref(probe, lambda _r: signal.raise_signal(signal.SIGINT))
    del probe
    assert ref() is None


class _NoRunner:
    def __init__(self, *args, **kwargs):
        raise AssertionError('the graph would start its nodes after the Ctrl-C')


def test_a_ctrl_c_during_the_scenario_check_is_not_lost(monkeypatch, capsys):
    monkeypatch.setattr(graph, 'check_scenario', _interrupt_where_python_ignores_it)
    monkeypatch.setattr(graph, 'Runner', _NoRunner)
    before = signal.getsignal(signal.SIGINT)
    assert graph.main(['--mode', 'lockstep']) == 130
    assert 'interrupted before any node started' in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is before          # the caller's handler is back


def test_a_ctrl_c_before_the_runner_takes_over_ends_it(monkeypatch, capsys):
    monkeypatch.setattr(graph, 'check_scenario', lambda _p: signal.raise_signal(signal.SIGINT))
    monkeypatch.setattr(graph, 'Runner', _NoRunner)
    assert graph.main(['--mode', 'lockstep']) == 130
    assert 'interrupted before any node started' in capsys.readouterr().err
