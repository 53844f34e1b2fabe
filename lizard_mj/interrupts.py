"""Ctrl-C as a request to stop: a search ends between evaluation batches and keeps its best.

Inside :func:`stop_requests` the first SIGINT only sets a flag (:func:`requested`); the search
(:class:`lizard_mj.biomech.optimize` trackers) checks it after each batch and stops as if its
budget were spent, so nothing depends on where Python happens to raise KeyboardInterrupt
(inside a MuJoCo call, a library's ``except:``). A second Ctrl-C raises KeyboardInterrupt as
usual.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_requested = threading.Event()


def requested() -> bool:
    """Whether Ctrl-C asked the running search to stop."""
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
