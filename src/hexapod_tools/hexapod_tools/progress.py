"""Progress of a long run in simulated seconds (or another unit: messages read), on stderr.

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

    With another ``unit`` the amounts are of that unit (``update(n)`` with the messages
    read so far, ``unit='messages'``).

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
    unit : str
        What is counted (default simulated seconds).
    decimals : int
        Decimals of the amounts and the rate shown (default 1).
    """

    def __init__(self, total_s: float, label: str, *, quiet: bool = False, stream: TextIO | None = None,
                 unit: str = 'sim s', decimals: int = 1) -> None:
        self.total_s = float(total_s)
        self.label = label
        self.unit = unit
        self._d = int(decimals)
        self.stream = sys.stderr if stream is None else stream
        self._bar = None
        self._tenths = 0                       # 10 % lines written so far
        self._t0 = time.perf_counter()
        self._on = not quiet and self.total_s > 0.0
        if self._on and getattr(self.stream, 'isatty', lambda: False)():
            from tqdm import tqdm
            d = self._d
            # unit with a leading space: tqdm's rate reads '12.34 sim s/s'
            self._bar = tqdm(total=self.total_s, desc=label, unit=' ' + unit, file=self.stream,
                             bar_format=f'{{desc}}: {{percentage:3.0f}}%|{{bar}}| {{n:.{d}f}}/{{total:.{d}f}} '
                                        f'{unit} [{{rate_noinv_fmt}}, {{remaining}} left]')

    def set_label(self, label: str) -> None:
        """Name what runs now (e.g. the bag being read) in the lines and the bar that follow."""
        self.label = label
        if self._bar is not None:
            self._bar.set_description_str(label)

    def write(self, text: str, file: TextIO | None = None) -> None:
        """Print a line (quiet or not) without breaking a live bar: tqdm clears it, prints,
        and draws it again below.

        Parameters
        ----------
        text : str
            The line, without its newline.
        file : text stream, optional
            Where (default this progress's stream).
        """
        file = self.stream if file is None else file
        if self._bar is not None:
            self._bar.write(text, file=file)
        else:
            print(text, file=file, flush=True)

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
            d, unit = self._d, self.unit
            self.stream.write(f'{self.label}: {10 * tenths:3d} % ({sim_s:.{d}f} of {self.total_s:.{d}f} {unit}, '
                              f'{rtf:.{d}f} {unit} per wall s, {left:.0f} s left)\n')
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
