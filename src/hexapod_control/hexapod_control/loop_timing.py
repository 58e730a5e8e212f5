"""Loop-timing statistics of a fixed-rate control loop (pure Python, no rclpy).

:class:`LoopTimer` is fed the steady-clock time at the start of every step and the
compute time of the step; it keeps the measured period (time since the previous
step), counts overruns and gives percentiles over a sliding window.  An *overrun* is
a step whose period exceeds ``overrun_factor`` (1.5) times the nominal period, or
whose compute time exceeds the nominal period (the step could not have finished in
its slot).  ``period_overruns=False`` counts only the latter: in lockstep the period is
set by the plant, not by this loop.  :class:`RollingStats` is the window itself (also used for latencies).
:class:`CommandDelayEstimator` estimates a realtime loop's sample-to-command delay from
its own timestamps (for the law's delay compensation).

Times are seconds; the caller supplies them (``time.perf_counter()`` or
``time.monotonic()``), which keeps this module deterministic under test.
"""
from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass


class RollingStats:
    """The last ``window`` samples of a quantity, with percentiles and the max."""

    def __init__(self, window: int = 2500) -> None:
        if window < 1:
            raise ValueError(f'window must be >= 1, got {window}')
        self._buf: deque[float] = deque(maxlen=int(window))
        self.count = 0

    def add(self, x: float) -> None:
        self._buf.append(float(x))
        self.count += 1

    def __len__(self) -> int:
        return len(self._buf)

    def percentile(self, q: float) -> float:
        """``q``-th percentile (0..100, nearest rank) of the window; NaN when empty."""
        if not self._buf:
            return math.nan
        data = sorted(self._buf)
        k = min(len(data) - 1, max(0, math.ceil(q / 100.0 * len(data)) - 1))
        return data[k]

    def max(self) -> float:
        return max(self._buf) if self._buf else math.nan

    def summary(self, prefix: str, scale: float = 1.0, unit: str = '') -> dict[str, str]:
        """``{prefix_p50: .., prefix_p99: .., prefix_max: ..}`` formatted for diagnostics."""
        def f(v):
            return 'nan' if math.isnan(v) else f'{v * scale:.4g}'
        return {f'{prefix}_p50{unit}': f(self.percentile(50)),
                f'{prefix}_p99{unit}': f(self.percentile(99)),
                f'{prefix}_max{unit}': f(self.max())}


@dataclass
class StepTiming:
    """Timing of one step: ``period_s`` is NaN for the first step (no predecessor)."""

    period_s: float
    compute_time_s: float
    overrun: bool


class LoopTimer:
    """Period, compute time and overruns of a loop with nominal period ``nominal_s``."""

    def __init__(self, nominal_s: float, overrun_factor: float = 1.5, window: int = 2500,
                 period_overruns: bool = True) -> None:
        if not (nominal_s > 0.0 and math.isfinite(nominal_s)):
            raise ValueError(f'nominal_s must be finite and > 0, got {nominal_s}')
        self.nominal_s = float(nominal_s)
        self.overrun_factor = float(overrun_factor)
        self.period_overruns = bool(period_overruns)
        self.period = RollingStats(window)
        self.compute = RollingStats(window)
        self.overruns = 0
        self.steps = 0
        self._last_start: float | None = None
        self._start: float | None = None

    def reset_period(self) -> None:
        """Forget the previous step (after a pause on purpose, e.g. lockstep waiting)."""
        self._last_start = None

    def start(self, now_s: float) -> None:
        """Call at the beginning of a step with the steady-clock time."""
        self._start = float(now_s)

    def stop(self, now_s: float) -> StepTiming:
        """Call at the end of the step; returns its timing and updates the statistics."""
        if self._start is None:
            raise RuntimeError('LoopTimer.stop() without start()')
        start, self._start = self._start, None
        compute = max(0.0, float(now_s) - start)
        period = math.nan if self._last_start is None else start - self._last_start
        self._last_start = start
        overrun = compute > self.nominal_s or (
            self.period_overruns and not math.isnan(period)
            and period > self.overrun_factor * self.nominal_s)
        self.steps += 1
        self.overruns += int(overrun)
        if not math.isnan(period):
            self.period.add(period)
        self.compute.add(compute)
        return StepTiming(period, compute, overrun)

    def summary(self) -> dict[str, str]:
        out = {'steps': str(self.steps), 'overruns': str(self.overruns)}
        out.update(self.period.summary('period', 1e3, '_ms'))
        out.update(self.compute.summary('compute', 1e3, '_ms'))
        return out


class CommandDelayEstimator:
    """Sample-to-command delay of a realtime loop, from the controller's own clock.

    The command computed from the sample stamped ``t_k`` reaches the valves at
    ``t_k + d`` with ``d = h_in + c + h_out``: the inbound transport ``h_in`` (stamp to
    receipt), the compute time ``c`` (receipt to publication) and the return transport
    ``h_out``, which the controller cannot see.  Estimate:
    ``d = median(publish - stamp) + median(receive - stamp)``, i.e. ``h_out`` taken
    equal to ``h_in`` (the same DDS path, the same message size order; the bench
    compares the estimate with the plant's measured arrival offsets).

    The medians are taken over consecutive blocks of ``window`` samples (the estimate
    changes once per block, cheap and steady); a sample whose ``receive - stamp`` or
    ``publish - stamp`` is negative or not below the period (clocks not synchronised,
    an old sample) is not used and is counted in :attr:`rejected`.

    That estimate was measured 0.05-0.2 ms high here (``h_in`` includes the plant's own
    time from its stamp to its publication, which ``h_out`` lacks), and the law's optimum
    is sharp (offline, true 0.65 ms: compensated 0.65 / 0.75 / 0.85 ms gives 0.067 /
    0.125 / 0.211 mm).  So where the command's consumer measures ``d`` itself (the
    plant's ``LegState.command_offset_s``: when the last command reached the valves,
    after its sample's stamp), pass it as ``measured_offset_s``: a block in which at
    least half the samples carry one (in ``[0, period)``) takes their median instead
    (:attr:`source` ``'plant'``; else ``'own clock'``).

    Parameters
    ----------
    period_s : float
        Control period (s), > 0.
    window : int
        Samples per block, >= 1.

    Attributes
    ----------
    estimate_s : float
        The current estimate (s), in ``[0, period_s)``; 0 until the first block is full.
    inbound_s, sample_to_publish_s : float
        The last block's medians of ``receive - stamp`` and ``publish - stamp`` (s); NaN
        before the first block.
    measured_s : float
        The last block's median of the measured offsets (s); NaN without one.
    source : str
        Where :attr:`estimate_s` came from: ``''`` (none yet), ``'own clock'``, ``'plant'``.
    rejected : int
    """

    def __init__(self, period_s: float, window: int = 50) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f'period_s must be finite and > 0, got {period_s}')
        if not (isinstance(window, int) and window >= 1):
            raise ValueError(f'window must be an int >= 1, got {window!r}')
        self.period_s = float(period_s)
        self.window = window
        self.estimate_s = 0.0
        self.inbound_s = self.sample_to_publish_s = self.measured_s = math.nan
        self.source = ''
        self.rejected = 0
        self._receive: list[float] = []
        self._publish: list[float] = []
        self._measured: list[float] = []

    def reset(self) -> None:
        """Forget the samples and the estimate (back to 0)."""
        self.estimate_s = 0.0
        self.inbound_s = self.sample_to_publish_s = self.measured_s = math.nan
        self.source = ''
        self._receive.clear()
        self._publish.clear()
        self._measured.clear()

    def add(self, receive_after_stamp_s: float, publish_after_stamp_s: float,
            measured_offset_s: float | None = None) -> bool:
        """One answered sample: its receipt and its command's publication, each measured
        from the sample's stamp (s), and optionally the delay its consumer measured for a
        recent command (s; ignored outside ``[0, period)``, e.g. the -1 of "not
        measured").  Returns True when the estimate was updated."""
        h_in, out = float(receive_after_stamp_s), float(publish_after_stamp_s)
        if not (0.0 <= h_in <= out < self.period_s):   # NaN fails too
            self.rejected += 1
            return False
        self._receive.append(h_in)
        self._publish.append(out)
        if measured_offset_s is not None and 0.0 <= float(measured_offset_s) < self.period_s:
            self._measured.append(float(measured_offset_s))
        if len(self._receive) < self.window:
            return False
        self.inbound_s = statistics.median(self._receive)
        self.sample_to_publish_s = statistics.median(self._publish)
        self.measured_s = statistics.median(self._measured) if self._measured else math.nan
        if 2 * len(self._measured) >= self.window:
            delay_s, self.source = self.measured_s, 'plant'
        else:
            delay_s, self.source = self.sample_to_publish_s + self.inbound_s, 'own clock'
        self.estimate_s = min(delay_s, 0.999 * self.period_s)
        self._receive.clear()
        self._publish.clear()
        self._measured.clear()
        return True
