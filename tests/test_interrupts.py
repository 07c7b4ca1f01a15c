import os
import signal

import pytest

from evar.interrupts import Terminated, deferred_interrupts


def test_the_first_signal_waits_for_a_safe_point_and_the_second_stops_at_once():
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    with deferred_interrupts() as interrupt:
        assert not interrupt.pending
        interrupt.raise_if_pending()  # nothing to raise
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupt.pending  # noted, not raised
        with pytest.raises(Terminated):
            interrupt.raise_if_pending()
        with pytest.raises(KeyboardInterrupt) as second:
            os.kill(os.getpid(), signal.SIGINT)
        assert not isinstance(second.value, Terminated)
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


def test_sigint_is_raised_as_keyboard_interrupt_and_disabled_defers_nothing():
    with deferred_interrupts() as interrupt:
        os.kill(os.getpid(), signal.SIGINT)
        with pytest.raises(KeyboardInterrupt) as raised:
            interrupt.raise_if_pending()
        assert not isinstance(raised.value, Terminated)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # whatever ran before
    try:
        with deferred_interrupts(enabled=False) as interrupt, pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)  # Python's own handler, untouched
    finally:
        signal.signal(signal.SIGINT, previous)
    assert not interrupt.pending
