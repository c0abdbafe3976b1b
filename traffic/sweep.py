"""One sweep runner for every study: points in parallel, every finished point on disk at once.

A study names its points (keys) and how to compute one; :func:`resume` reads
the points already on disk, computes the others (in this process, in local
worker processes, or on a Dask cluster) and appends each row to the
JSON-lines checkpoint as soon as it arrives, from this process only, so rows
never interleave. A line that does not parse (a run killed while writing) is
skipped with a :class:`SweepWarning`; a point whose computation raises is
recorded as failed with its error, and the sweep goes on (a later run tries
it again). Where the points run is set around the study::

    with traffic.sweep.config(jobs=2):                      # two local processes
        studies.sensitivity("alpha", checkpoint="rows.jsonl")
    with traffic.sweep.config(scheduler="tcp://host:8786"):  # a Dask cluster (the cluster extra)
        ...
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import json
import math
import os
import pathlib
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

from sampledata.errors import InvalidValueError

__all__ = ["SweepWarning", "SweepConfig", "config", "resume", "read_rows", "failed_points", "load_line", "strict",
           "checkpoint_part"]


class SweepWarning(UserWarning):
    """A checkpoint line was skipped, or points of a sweep failed."""


@dataclass(frozen=True)
class SweepConfig:
    """Where a sweep's points run.

    Attributes
    ----------
    jobs : int
        Local worker processes (1: in this process; 0: one per core).
    scheduler : str or None
        Address of a Dask distributed scheduler; when given, `jobs` is not used.
    progress : bool or None
        Progress on stderr: a bar on a terminal, otherwise a line at most every
        :data:`LINE_EVERY` seconds (True); nothing (False); a bar on a terminal
        and nothing otherwise (None, the library's default: a notebook's
        output stays clean). The command line passes True unless ``--quiet``.
    """

    jobs: int = 1
    scheduler: str | None = None
    progress: bool | None = None

    def __post_init__(self) -> None:
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 0:
            raise InvalidValueError(f"jobs must be an integer >= 0 (0: every core); got {self.jobs!r}")
        if self.scheduler is not None and not isinstance(self.scheduler, str):
            raise InvalidValueError(f"scheduler must be an address string; got {self.scheduler!r}")


_CONFIG: contextvars.ContextVar[SweepConfig] = contextvars.ContextVar("sweep_config", default=SweepConfig())


@contextlib.contextmanager
def config(jobs: int = 1, scheduler: str | None = None, progress: bool | None = None) -> Iterator[SweepConfig]:
    """Run the sweeps of the studies called inside in parallel or on a cluster.

    Parameters
    ----------
    jobs : int, optional
        Local worker processes (0: one per core).
    scheduler : str, optional
        A Dask distributed scheduler's address.
    progress : bool, optional
        Progress on stderr (:class:`SweepConfig`; default: a bar when stderr is a terminal).

    Yields
    ------
    SweepConfig
    """
    token = _CONFIG.set(SweepConfig(jobs, scheduler, progress))
    try:
        yield _CONFIG.get()
    finally:
        _CONFIG.reset(token)


#: How a checkpoint writes the floats JSON has no numbers for (standard JSON, which other tools read).
NON_FINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def _key(value):
    if isinstance(value, str) and value in NON_FINITE:
        return NON_FINITE[value]
    return tuple(_key(v) for v in value) if isinstance(value, list) else value


def load_line(line: str) -> dict:
    """One checkpoint line as a dict, its non-finite floats (written by name) as floats again, lists as tuples.

    Parameters
    ----------
    line : str
        A line of a JSON-lines checkpoint (standard JSON; the older lines with
        bare ``NaN`` and ``Infinity`` read too).

    Returns
    -------
    dict
    """
    return {k: _key(v) for k, v in json.loads(line).items()}


def _name(value: float) -> str:
    return "NaN" if value != value else ("Infinity" if value > 0 else "-Infinity")


def strict(value, spell: Callable[[float], Any] = _name):
    """`value` as standard JSON: every non-finite float as ``spell(x)``.

    Parameters
    ----------
    value : JSON-like
        Numbers, strings, dicts, lists and tuples, nested.
    spell : callable, optional
        What a non-finite float becomes; by default its name in
        :data:`NON_FINITE` (a checkpoint's, read back by :func:`load_line`).
        The command line's objects spell it null.

    Returns
    -------
    JSON-like
        Tuples as lists.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return spell(value)
    if isinstance(value, dict):
        return {k: strict(v, spell) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v, spell) for v in value]
    return value


def read_rows(path, row_type, key_of: Callable) -> dict:
    """The finished rows of a checkpoint, by key; unreadable lines are skipped with a warning.

    Parameters
    ----------
    path : path
        JSON-lines file (missing: no rows).
    row_type : type
        The frozen row dataclass.
    key_of : callable
        ``key_of(row)`` gives a row's key.

    Returns
    -------
    dict
        Key to row (the last line of a key wins).
    """
    path = pathlib.Path(path)
    done: dict = {}
    if not path.exists():
        return done
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            data = load_line(line)
            if "__failed__" in data:
                continue
            row = row_type(**data)
        except (ValueError, TypeError) as exc:
            warnings.warn(f"{path}:{i}: skipped an unreadable line ({exc}); its point is computed again",
                          SweepWarning, stacklevel=3)
            continue
        done[key_of(row)] = row
    return done


def failed_points(path) -> dict:
    """The points a checkpoint records as failed and not finished since, with their errors.

    Parameters
    ----------
    path : path
        JSON-lines checkpoint.

    Returns
    -------
    dict
        Key to error message.
    """
    path = pathlib.Path(path)
    failed: dict = {}
    if path.exists():
        for line in path.read_text().splitlines():
            with contextlib.suppress(ValueError):
                data = json.loads(line)
                if "__failed__" in data:
                    failed[_key(data["__failed__"])] = data["error"]
    return failed


#: Seconds between two progress lines when stderr is not a terminal (a log, CI, a pipe).
LINE_EVERY = 10.0


class _Lines:
    """Progress as lines, for a stderr that is not a terminal: points done, time spent, time left.

    A line comes at most every :data:`LINE_EVERY` seconds, and at least that
    often while a long point runs (a heartbeat thread), so a log never falls silent.
    """

    def __init__(self, what: str, total: int, resumed: int):
        self.what, self.total, self.resumed, self.done = what, total, resumed, 0
        self.start = self.last = time.perf_counter()
        kept = f" ({resumed} resumed from the checkpoint)" if resumed else ""
        print(f"  {what}: {total} point{'s' if total != 1 else ''} to compute{kept}", file=sys.stderr, flush=True)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._beat = threading.Thread(target=self._heartbeat, daemon=True)
        self._beat.start()

    def _line(self, now: float) -> None:
        self.last = now
        spent = now - self.start
        if self.done == 0:
            tail = ", the first still running"
        elif self.done < self.total:
            tail = f", about {_duration(spent / self.done * (self.total - self.done))} left"
        else:
            tail = ""
        print(f"  {self.what}: {self.done}/{self.total} points in {_duration(spent)}{tail}", file=sys.stderr,
              flush=True)

    def _heartbeat(self) -> None:
        while not self._stop.wait(LINE_EVERY / 4):
            with self._lock:
                now = time.perf_counter()
                if now - self.last >= LINE_EVERY:
                    self._line(now)

    def update(self) -> None:
        with self._lock:
            self.done += 1
            now = time.perf_counter()
            if now - self.last >= LINE_EVERY or self.done == self.total:
                self._line(now)

    def close(self) -> None:
        self._stop.set()
        self._beat.join()


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _attempt(compute: Callable, key, single_threaded: bool):
    """One point, with its error instead of an exception (runs in the worker)."""
    if single_threaded:
        # each worker process on one core: the simulator's threads would fight over them
        import numba

        numba.set_num_threads(1)
    try:
        return key, compute(key), None
    except Exception as exc:  # noqa: BLE001 - a failed point is a result of the sweep
        return key, None, f"{type(exc).__name__}: {exc}"


def _results(compute: Callable, keys: list, cfg: SweepConfig):
    """``(key, row, error)`` for every key, as the points finish."""
    if cfg.scheduler is not None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise InvalidValueError("a scheduler needs dask.distributed: pip install '.[cluster]'") from None
        with Client(cfg.scheduler) as client:
            futures = [client.submit(_attempt, compute, k, False, pure=False) for k in keys]
            for fut in as_completed(futures):
                yield fut.result()
        return
    jobs = cfg.jobs or os.cpu_count() or 1
    if jobs == 1 or len(keys) <= 1:
        for k in keys:
            yield _attempt(compute, k, False)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=min(jobs, len(keys)), backend="loky", return_as="generator_unordered")
    yield from parallel(delayed(_attempt)(compute, k, True) for k in keys)


def checkpoint_part(checkpoint, part: str) -> pathlib.Path | None:
    """The file of one table of a study with several: `part` inserted before the checkpoint's suffix.

    Parameters
    ----------
    checkpoint : path or None
        The study's checkpoint (None: keep nothing).
    part : str
        The table's name.

    Returns
    -------
    pathlib.Path or None
        ``study.part.jsonl`` for ``study.jsonl`` (the suffix ``.jsonl`` when there is none).
    """
    if checkpoint is None:
        return None
    p = pathlib.Path(checkpoint)
    return p.with_name(f"{p.stem}.{part}{p.suffix or '.jsonl'}")


def resume(checkpoint, row_type, keys: Iterable, key_of: Callable, compute: Callable) -> tuple:
    """Rows for `keys`: read from a checkpoint where done, the others computed and appended as they finish.

    Where the points run is set by :func:`config`.

    Parameters
    ----------
    checkpoint : path or None
        JSON-lines file of finished rows (None: keep nothing).
    row_type : type
        The frozen row dataclass.
    keys : iterable
        The rows wanted, in order.
    key_of : callable
        ``key_of(row)`` gives a row's key.
    compute : callable
        ``compute(key)`` gives a missing row.

    Returns
    -------
    tuple
        The rows of `keys` that exist, in order; failed points are left out
        (a :class:`SweepWarning` names them, and :func:`failed_points` reads them).
    """
    keys = list(keys)
    path = pathlib.Path(checkpoint) if checkpoint is not None else None
    done = read_rows(path, row_type, key_of) if path is not None else {}
    todo = list(dict.fromkeys(k for k in keys if k not in done))
    cfg = _CONFIG.get()
    failures = {}
    if path is not None and todo and path.exists() and path.stat().st_size:
        with path.open("rb") as fh:
            fh.seek(-1, os.SEEK_END)
            torn = fh.read(1) != b"\n"
        if torn:  # a run killed mid-line: start the next row on a line of its own
            with path.open("a") as fh:
                fh.write("\n")
    bar: Any = None
    if todo and cfg.progress is not False and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(todo), file=sys.stderr, desc=row_type.__name__, leave=False)
    elif todo and cfg.progress:
        bar = _Lines(row_type.__name__, len(todo), len(keys) - len(todo))
    try:
        for key, row, error in _results(compute, todo, cfg):
            record = {"__failed__": key, "error": error} if error else dataclasses.asdict(row)
            if error:
                failures[key] = error
            else:
                done[key] = row
            if path is not None:
                with path.open("a") as fh:
                    fh.write(json.dumps(strict(record), allow_nan=False) + "\n")
            if bar is not None:
                bar.update()
    finally:
        if bar is not None:
            bar.close()
    if failures:
        listed = "; ".join(f"{k!r}: {e}" for k, e in list(failures.items())[:5])
        warnings.warn(f"{len(failures)} of {len(todo)} points failed and are left out ({listed})", SweepWarning,
                      stacklevel=2)
    return tuple(done[k] for k in keys if k in done)
