"""The controller's loop logic (hexapod_control.sampling) on a hand-driven clock, no ROS."""
from __future__ import annotations

import pytest

from hexapod_control.sampling import LockstepSequencer, RealtimeSampler, SamplerConfig

T = 0.002
NS = 1_000_000_000


def _only_step(d):
    assert len(d.steps) == 1, d
    return d.steps[0]


# --- lockstep ----------------------------------------------------------------------------

def test_lockstep_waits_for_its_reference_and_answers_in_order():
    q = LockstepSequencer()
    assert q.on_state('s0', 0, 0.0).steps == () and q.pending == 1
    assert q.on_state('s1', 1, 0.1).steps == ()
    d = q.on_reference('r0', 0)
    assert [(s.state, s.reference, s.reason) for s in d.steps] == [('s0', 'r0', '')]
    d = q.on_reference('r1', 1)
    assert [(s.state, s.reference) for s in d.steps] == [('s1', 'r1')]
    assert q.on_reference('r2', 2).steps == ()     # ahead of its state, as normally
    d = q.on_state('s2', 2, 0.2)
    assert [(s.state, s.reference, s.t_recv_s) for s in d.steps] == [('s2', 'r2', 0.2)]
    assert q.pending == 0 and q.buffered == 0 and q.counts['references_missing'] == 0


def test_lockstep_a_reference_that_cannot_come_gives_the_safe_output():
    q = LockstepSequencer()
    q.on_state('s0', 0, 0.0)
    d = q.on_reference('r1', 1)          # in-order publisher: r0 is lost for good
    s = _only_step(d)
    assert s.state == 's0' and s.reference is None and s.reason == 'leg reference 0 missing'
    assert d.notes[0].kind == 'reference_missing' and q.counts['references_missing'] == 1
    assert _only_step(q.on_state('s1', 1, 0.0)).reference == 'r1'


def test_lockstep_duplicates_are_ignored_and_zero_restarts():
    q = LockstepSequencer()
    for k in range(3):
        q.on_reference(f'r{k}', k)
        q.on_state(f's{k}', k, 0.0)
    d = q.on_state('again', 1, 0.0)
    assert d.steps == () and d.notes[0].kind == 'duplicate' and q.counts['duplicate_leg_states'] == 1
    q.on_state('s3', 3, 0.0)             # waits for r3
    d = q.on_state('new', 0, 0.0)
    assert d.restart and q.counts['restarts'] == 1 and '1 pending states dropped' in d.notes[0].message
    assert _only_step(q.on_reference('n0', 0)).state == 'new'


# --- realtime ----------------------------------------------------------------------------

def _sampler(**kw):
    return RealtimeSampler(SamplerConfig(**kw))


def _feed(smp, k, now, ref_lag_ns=0, ref=True):
    stamp = k * 2_000_000
    if ref:
        smp.on_reference(f'r{k}', stamp - ref_lag_ns, now)
    smp.on_state(f's{k}', k, stamp, now)


def test_realtime_nothing_before_state_and_reference():
    smp = _sampler()
    assert smp.step(0.0) == ((), (), False)
    smp.on_state('s0', 0, 0, 0.0)
    d = smp.step(0.0)
    assert d.steps == () and d.notes[0].kind == 'no_reference' and smp.counts['references_missing'] == 1


def test_realtime_steps_over_gaps_and_aligns_the_reference():
    smp = _sampler()
    _feed(smp, 1, 0.0, ref_lag_ns=1_500_000)
    s = _only_step(smp.step(0.0))
    assert (s.reason, s.dt_s, s.reference) == ('', T, 'r1')
    assert s.ref_shift_s == pytest.approx(1.5e-3, abs=1e-15)
    assert smp.step(0.0001).steps == () and smp.counts['ticks_without_new_sample'] == 1
    _feed(smp, 4, 0.003)                 # 2 and 3 lost
    s = _only_step(smp.step(0.003))
    assert s.dt_s == pytest.approx(3 * T) and smp.counts['samples_skipped'] == 2


def test_realtime_reference_too_far_from_the_state_is_refused():
    smp = _sampler(max_reference_shift_s=0.03)
    _feed(smp, 1, 0.0, ref_lag_ns=29_000_000)
    assert _only_step(smp.step(0.0)).reason == ''
    _feed(smp, 2, 0.002, ref_lag_ns=31_000_000)
    d = smp.step(0.002)
    s = _only_step(d)
    assert s.reference == 'r2' and 'sampled 31.0 ms from the leg_state' in s.reason and not s.stale
    assert smp.counts['reference_stamp_mismatch'] == 1 and d.notes[-1].kind == 'mismatch'


@pytest.mark.parametrize('late', ['state', 'reference'])
def test_realtime_watchdog_trips_once_and_resumes_over_one_period(late):
    cfg = SamplerConfig(state_timeout_s=3 * T, reference_timeout_s=10 * T)
    smp = RealtimeSampler(cfg)
    _feed(smp, 1, 0.0)
    smp.step(0.0)
    timeout = cfg.state_timeout_s if late == 'state' else cfg.reference_timeout_s
    if late == 'reference':              # states keep coming, the reference does not
        for k in range(2, 11):
            _feed(smp, k, (k - 1) * T, ref=False)
            assert _only_step(smp.step((k - 1) * T)).reason == ''
        now = 0.0 + timeout
        assert not smp.watchdog_due(now)
        now += 1e-6
        _feed(smp, 12, now, ref=False)
    else:
        now = timeout
        assert not smp.watchdog_due(now)
        now += 1e-6
    assert smp.watchdog_due(now)
    d = smp.step(now)
    s = _only_step(d)
    assert s.stale and s.reference is None and f'no fresh leg_{late}' in s.reason
    assert [n.kind for n in d.notes] == ['trip', 'watchdog'] and smp.safe
    d = smp.step(now + T)
    assert [n.kind for n in d.notes] == ['watchdog'] and smp.counts['watchdog_trips'] == 1
    _feed(smp, 40, now + 2 * T)          # fresh data: resume over one period, not the gap
    d = smp.step(now + 2 * T)
    s = _only_step(d)
    assert s.reason == '' and s.dt_s == T and d.notes[0].kind == 'resumed' and not smp.safe
    assert smp.counts['samples_skipped'] == 0


def test_realtime_config_is_validated():
    with pytest.raises(ValueError, match='reference_timeout_s'):
        SamplerConfig(reference_timeout_s=0.05, max_reference_shift_s=0.03)
    SamplerConfig(reference_timeout_s=0.05, max_reference_shift_s=0.03, align_reference=False)
    for bad in (0.0, -1.0, float('nan')):
        with pytest.raises(ValueError, match='state_timeout_s'):
            SamplerConfig(state_timeout_s=bad)
