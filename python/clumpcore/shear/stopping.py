"""Stopping a running test on request: SIGTERM or a first Ctrl-C sets ``STOP``; the test writes a
checkpoint at its current chunk's end and raises ``TestStopped``."""
from __future__ import annotations

import contextlib
import logging
import signal
import threading

__all__ = ["STOP", "TestStopped", "stop_on_signals"]
log = logging.getLogger("clumpcore.shear")

STOP = {"signal": None}


class TestStopped(Exception):
    """A test stopped on request (SIGTERM, or the first Ctrl-C) at a chunk's end, after writing
    its checkpoint: ``--resume`` continues it bit-identically."""

    __test__ = False     # not a pytest class


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGTERM, signal.SIGINT)):
    """While inside, SIGTERM or a first Ctrl-C asks a running test to stop at the end of its
    current chunk (a checkpoint is written, then ``TestStopped`` is raised); a second Ctrl-C
    interrupts at once. Outside the main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if STOP["signal"] is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        STOP["signal"] = signal.Signals(signum).name
        log.warning("%s: stopping at the end of this chunk (a checkpoint is written; --resume continues)",
                    STOP["signal"])

    old = {s: signal.signal(s, handler) for s in signals}
    STOP["signal"] = None
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        STOP["signal"] = None
