"""Signals as the command handles them: SIGTERM and SIGHUP raise :class:`Interrupted` where
the program is, so that it cleans up as on Ctrl-C; while an engine starts (a Dask cluster,
which an interrupt would leave half made), signals wait until it has started, and then stop
it before they take effect."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import TypeVar

from ..engine import Engine

HANDLED = (signal.SIGTERM, signal.SIGHUP)
_pending: list[int] | None = None  #: signals held while an engine starts
E = TypeVar("E", bound=Engine)


class Interrupted(KeyboardInterrupt):
    """A signal, raised where the program is (SIGINT too, while held)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def raise_interrupted(signum: int, frame: object) -> None:
    if _pending is not None:
        _pending.append(signum)
        return
    raise Interrupted(signum)


def install() -> dict[int, object]:
    """Handle SIGTERM and SIGHUP (in the main thread); returns the handlers replaced."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in HANDLED:
            previous[sig] = signal.signal(sig, raise_interrupted)
    return previous


def start_engine(make: Callable[[], E]) -> E:
    """``make()`` with SIGINT, SIGTERM and SIGHUP held until it returns; a signal that came
    meanwhile stops the engine made, then is raised."""
    global _pending
    if threading.current_thread() is not threading.main_thread():
        return make()
    _pending = []
    handler = signal.signal(signal.SIGINT, raise_interrupted)
    try:
        engine = make()
    finally:
        pending, _pending = _pending, None
        signal.signal(signal.SIGINT, handler)
    if pending:
        engine.close()
        raise Interrupted(pending[0])
    return engine
