"""One BLAS thread while the package works: its matrices are small, and threads only wait on each other.

Most of the package's linear algebra is thousands of small products and
exponentials (a 2x2 ``expm`` in 0.01 ms). OpenBLAS splits even those across
its threads, and with another busy process on the machine the threads wait
for each other: a 3x3 ``expm`` was 175 times slower, and an 86x86 one is 30
times slower than on one thread even on an idle machine (2 cores). So every
public computation runs inside :func:`one_blas_thread`: the BLAS libraries
loaded in the process are limited to one thread on entry and given back
their setting on exit (threadpoolctl), nested calls cost nothing, and the
user's own setting outside the call is never changed. Where one
factorisation is large enough for threads to pay (the dense SDP's Schur
complement), :func:`blas_threads_for` gives the setting back for its extent.

Imports nothing from the package.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from typing import Any, Callable, Iterator, TypeVar

__all__ = ["one_blas_thread", "blas_threads_for"]

#: A dense factorisation of at least this order gets the user's threads back.
THREADED_ORDER = 1000

F = TypeVar("F", bound=Callable[..., Any])

_lock = threading.Lock()
_depth = 0
_limiter: Any = None
#: The limiter of the outermost call and the most threads a BLAS library had before it (the user's).
_saved: list[tuple[Any, int]] = []


def _controller() -> Any:
    global _limiter
    if _limiter is None:
        from threadpoolctl import ThreadpoolController
        _limiter = ThreadpoolController()
    return _limiter


def _enter() -> None:
    global _depth
    with _lock:
        _depth += 1
        if _depth == 1:
            controller = _controller()
            before = max((m["num_threads"] for m in controller.info() if m["user_api"] == "blas"), default=1)
            _saved.append((controller.limit(limits=1, user_api="blas"), before))


def _exit() -> None:
    global _depth
    with _lock:
        _depth -= 1
        if _depth == 0:
            _saved.pop()[0].restore_original_limits()


def one_blas_thread(func: F) -> F:
    """Run `func` with the process's BLAS on one thread (module notes); the setting is restored after.

    Parameters
    ----------
    func : callable

    Returns
    -------
    callable
        `func`, wrapped; ``wrapper.__one_blas_thread__`` is True.
    """
    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if _depth:
            return func(*args, **kwargs)
        _enter()
        try:
            return func(*args, **kwargs)
        finally:
            _exit()

    wrapper.__one_blas_thread__ = True  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


@contextlib.contextmanager
def blas_threads_for(order: int) -> Iterator[None]:
    """Inside :func:`one_blas_thread`, the user's own BLAS threads back for a factorisation of this `order`.

    Below :data:`THREADED_ORDER` (or outside a limited call) nothing changes.
    """
    if order < THREADED_ORDER or not _saved:
        yield
        return
    _, threads = _saved[-1]
    if threads <= 1:
        yield
        return
    wider = _controller().limit(limits=threads, user_api="blas")
    try:
        yield
    finally:
        wider.restore_original_limits()
