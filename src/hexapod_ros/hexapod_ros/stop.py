"""The first SIGINT/SIGTERM as a flag, so a node can finish its run before it exits (ROS-free).

rclpy's own handlers shut the context down at once: a node could then neither publish
what it counted nor wait for its readers to acknowledge its last samples, and a recorder
lost what DDS had delivered but it had not yet taken.  With rclpy initialised with
``SignalHandlerOptions.NO`` and :class:`StopSignal` installed, the spin loop polls
``signum`` and the node finishes while its context is still valid
(:func:`hexapod_ros.spin.run`, the recorder's ``spin_then_drain``).
"""
from __future__ import annotations

import signal

__all__ = ['StopSignal']


class StopSignal:
    """SIGINT/SIGTERM handler: the first signal asks the loop to stop (and finish), a
    second one raises KeyboardInterrupt to abandon the finish."""

    def __init__(self) -> None:
        self.signum: int | None = None   # the first signal received, None before

    def __call__(self, signum: int, frame: object = None) -> None:  # noqa: ARG002
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def install(self) -> None:
        """Handle SIGINT and SIGTERM with this object (main thread only)."""
        signal.signal(signal.SIGINT, self)
        signal.signal(signal.SIGTERM, self)
