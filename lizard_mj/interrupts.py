"""Ctrl-C as a request to stop: a search ends between evaluation batches and keeps its best.

Inside :func:`stop_requests` the first SIGINT only sets a flag (:func:`requested`); the search
(:class:`lizard_mj.biomech.optimize` trackers) checks it after each batch and stops as if its
budget were spent, so nothing depends on where Python happens to raise KeyboardInterrupt
(inside a MuJoCo call, a library's ``except:``). A second Ctrl-C raises KeyboardInterrupt as
usual.

SIGTERM (:func:`on_sigterm`, installed by the command line) raises :class:`Terminated` where
Python runs next, and since a library's bare ``except:`` may swallow that raise (pycma has
several), it also sets a flag that every stop check (:func:`requested`) turns into the same
raise: a terminated run stops at the latest after the batch in progress.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_requested = threading.Event()
_terminated = threading.Event()


class Terminated(BaseException):
    """SIGTERM: the run stops and cleans up as for a second Ctrl-C (exit status 143)."""


def on_sigterm(signum, frame) -> None:
    """SIGTERM's handler: remember it, and raise :class:`Terminated` here."""
    _terminated.set()
    raise Terminated


def forget_termination() -> None:
    """Clear a SIGTERM remembered by :func:`on_sigterm` (a new command starts)."""
    _terminated.clear()


def requested() -> bool:
    """Whether Ctrl-C asked the running search to stop; raises :class:`Terminated` after SIGTERM."""
    if _terminated.is_set():
        raise Terminated
    return _requested.is_set()


@contextlib.contextmanager
def stop_requests() -> Iterator[None]:
    """While inside, the first SIGINT is a stop request; the previous handler comes back after.

    Outside the main thread (where signal handlers cannot be set) nothing changes.
    """
    _requested.clear()
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame) -> None:
        if _requested.is_set():
            raise KeyboardInterrupt
        _requested.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Interrupted(Exception):  # noqa: N818 - what happened, not an error of the user's
    """Ctrl-C stopped a run after it kept what it had; the message says where that is.

    The command line prints ``lizard-mj: interrupted: <message>`` and exits with status 130.
    """
