"""Progress of a long run in simulated seconds, on stderr.

On a terminal a live tqdm bar (simulated time of the total, the real-time factor as
simulated seconds per wall second, the time left); otherwise one line at each 10 % (a
log or CI reads those); nothing when quiet.
"""
from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``update(sim_s)`` with the simulated time reached (s); ``close()`` at the end.

    Parameters
    ----------
    total_s : float
        Simulated seconds of the whole run (> 0).
    label : str
        What runs (e.g. ``paper_sim/ncfs``).
    quiet : bool
        Show nothing.
    stream : text stream, optional
        Where to write (default ``sys.stderr``); a live bar only if it is a terminal.
    """

    def __init__(self, total_s: float, label: str, *, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.total_s = float(total_s)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self._bar = None
        self._tenths = 0                       # 10 % lines written so far
        self._t0 = time.perf_counter()
        self._on = not quiet and self.total_s > 0.0
        if self._on and getattr(self.stream, 'isatty', lambda: False)():
            from tqdm import tqdm
            self._bar = tqdm(total=self.total_s, desc=label, unit='sim s', file=self.stream,
                             bar_format='{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim s '
                                        '[{rate_noinv_fmt}, {remaining} left]')

    def update(self, sim_s: float) -> None:
        if not self._on:
            return
        sim_s = min(float(sim_s), self.total_s)
        if self._bar is not None:
            self._bar.update(sim_s - self._bar.n)
            return
        tenths = int(10 * sim_s / self.total_s + 1e-9)
        if tenths > self._tenths:
            self._tenths = tenths
            wall = time.perf_counter() - self._t0
            rtf = sim_s / wall if wall > 0 else float('inf')
            left = (self.total_s - sim_s) / rtf if rtf > 0 else float('inf')
            self.stream.write(f'{self.label}: {10 * tenths:3d} % ({sim_s:.1f} of {self.total_s:.1f} sim s, '
                              f'{rtf:.1f} sim s per wall s, {left:.0f} s left)\n')
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
