"""Stopping on SIGINT and SIGTERM, at once or at a safe point.

The ``evar`` command turns SIGTERM (``timeout``, job schedulers, ``docker stop``, the end of a
session) into :class:`Terminated`, a ``KeyboardInterrupt``, so every command stops as on
Ctrl-C. A training loop cannot stop just anywhere: half an optimiser step is no state to save.
Inside :func:`deferred_interrupts` the first SIGINT or SIGTERM is only noted; the loop asks
at the end of an iteration, checkpoints, and then raises it. A second signal stops at once.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class Terminated(KeyboardInterrupt):
    """SIGTERM: stop like Ctrl-C (exit code 143 from the ``evar`` command)."""


def raise_terminated(signum: int, frame: FrameType | None) -> None:
    """A SIGTERM handler that raises :class:`Terminated`."""
    raise Terminated


class PendingInterrupt:
    """The signal noted inside :func:`deferred_interrupts`, if any."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def pending(self) -> bool:
        """Whether a SIGINT or SIGTERM arrived and waits to be raised."""
        return self.signum is not None

    def raise_if_pending(self) -> None:
        """Raise the noted signal as :class:`Terminated` (SIGTERM) or ``KeyboardInterrupt``."""
        if self.signum is not None:
            raise Terminated if self.signum == signal.SIGTERM else KeyboardInterrupt

    def _note(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:  # the second one: stop now
            raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt
        self.signum = signum


@contextmanager
def deferred_interrupts(enabled: bool = True) -> Iterator[PendingInterrupt]:
    """Within the block, note the first SIGINT or SIGTERM instead of raising it (see the
    module docstring); the previous handlers come back on exit. Outside the main thread, or
    with ``enabled=False``, signals act as before and nothing is ever pending."""
    pending = PendingInterrupt()
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield pending
        return
    previous = {s: signal.signal(s, pending._note) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield pending
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
