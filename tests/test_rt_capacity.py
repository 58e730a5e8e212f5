"""The realtime graph tests' gate (tests/rt_capacity.py): when it lets them run."""
import pytest

from rt_capacity import RT_LOAD_MAX, Capacity

BUDGET = 1.9


@pytest.mark.parametrize('per_second, polls, probe, holds', [
    ((1.40, 1.45, 1.42), None, (0.0015, 0, 996), True),
    ((1.58, 1.60, 1.55), None, (0.0015, 0, 996), False),           # the earlier machine's load
    ((1.72, 1.70, 1.71), None, None, 1.71 <= RT_LOAD_MAX * BUDGET),  # at the margin, no signal
    ((1.85, 1.82, 1.88), None, (0.0016, 0, 996), False),            # this machine: nothing seen, too loaded
    ((1.20, 1.25, 1.30), 3, None, False),                           # the kernel seen throttling
    ((1.20, 1.25, 1.30), 0, (0.0454, 3, 4678), False),              # a probe held 45 ms
    ((1.20, 1.25, 1.30), 0, (0.0007, 0, 996), True),
])
def test_the_gate_runs_the_tests_only_below_the_margin_and_without_throttling(per_second, polls, probe, holds):
    cap = Capacity(per_second, BUDGET, throttled_polls=polls, polls=38 if polls is not None else 0, probe=probe)
    assert cap.holds == holds
    assert ', '.join(f'{c:.2f}' for c in per_second) in cap.figures and 'sched_rt_runtime_us' in cap.figures
    assert ('throttled them at' in cap.figures) == (polls is not None)
    assert ('probes, one per CPU' in cap.figures) == (probe is not None)


def test_nothing_measured_lets_the_tests_run_and_says_why():
    cap = Capacity((), BUDGET, 'the graph did not start its clock')
    assert cap.holds and 'not measured (the graph did not start its clock)' in cap.figures
