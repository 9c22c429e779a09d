"""Parameter sweeps on processes or a dask cluster: :func:`sweep`.

``sweep(fn, points)`` is ``[fn(p) for p in points]`` run in parallel: on local processes
(:class:`concurrent.futures.ProcessPoolExecutor`) by default, in this process with
``workers=1``, or on a :class:`dask.distributed.Client` when one is given (the optional extra
``hybrid[dask]``). `fn` and the points travel by pickle: a module-level function, or a
:func:`functools.partial` of one, with picklable arguments (every system of ``systems/``
pickles).
"""

from __future__ import annotations

import os
import pickle
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from typing import Any

from ._errors import SweepError
from ._validate import check_bool, check_int

__all__ = ["sweep"]

#: a sweep is "long" (its progress is shown) once it has run this many seconds
_PROGRESS_DELAY = 2.0


def sweep(fn: Callable[[Any], Any], points: Iterable, *, client=None, workers: int | None = None,
          progress: bool = True) -> list:
    """``[fn(p) for p in points]``, computed in parallel, in the order of `points`.

    Parameters
    ----------
    fn : callable ``fn(point) -> result``
        Picklable (a module-level function or a ``functools.partial`` of one) unless
        ``workers=1``; its results must pickle too.
    points : iterable
        The parameter points (each passed to `fn` as its one argument).
    client : dask.distributed.Client, optional
        Run on this dask cluster (``pip install hybrid[dask]``) instead of local processes.
    workers : int, optional
        Local processes (default ``os.cpu_count()``); 1 runs every point in this process, in
        order. Ignored with a `client`.
    progress : bool
        Show progress on stderr once the sweep has run 2 s: a ``tqdm`` bar when tqdm is
        installed (``hybrid[progress]``), a plain counter otherwise.

    Returns
    -------
    list
        ``fn(points[i])`` at position i.

    Raises
    ------
    ValueError
        If `fn` is not callable, does not pickle (with more than one worker or a client), or
        `workers` is not an int ≥ 1.
    SweepError
        If `fn` raised for a point: the first failing point in point order among those that
        ran is named (``.index``, ``.point``), its exception chained as ``__cause__``, and
        ``.results`` holds every result computed (the points not yet started are cancelled).
    """
    if not callable(fn):
        raise ValueError(f"`fn` must be callable as fn(point); got {type(fn).__name__}.")
    points = list(points)
    workers = (os.cpu_count() or 1) if workers is None else check_int(workers, "workers", 1)
    bar = _Progress(len(points), check_bool(progress, "progress"))
    try:
        if client is not None:
            _check_pickles(fn)
            results, failures = _on_dask(client, fn, points, bar)
        elif workers == 1 or len(points) <= 1:
            results, failures = _in_process(fn, points, bar)
        else:
            _check_pickles(fn)
            results, failures = _on_processes(fn, points, min(workers, len(points)), bar)
    finally:
        bar.close()
    if failures:
        index = min(failures)
        err = failures[index]
        text = repr(points[index])
        text = text if len(text) <= 200 else text[:197] + "..."
        raise SweepError(f"`fn` raised for point {index} ({text}): {type(err).__name__}: {err}",
                         index, points[index], results) from err
    return [results[i] for i in range(len(points))]


def _check_pickles(fn) -> None:
    try:
        pickle.dumps(fn)
    except Exception as err:  # pickle raises PicklingError, AttributeError, TypeError, ...
        raise ValueError(f"`fn` must pickle to run in other processes (a module-level function "
                         f"or a functools.partial of one); pickling it failed: {err}. Use "
                         "workers=1 to run it in this process.") from err


def _in_process(fn, points, bar):
    results: dict[int, Any] = {}
    for i, p in enumerate(points):
        try:
            results[i] = fn(p)
        except Exception as err:
            return results, {i: err}
        bar.update()
    return results, {}


def _on_processes(fn, points, workers, bar):
    results: dict[int, Any] = {}
    failures: dict[int, BaseException] = {}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(fn, p): i for i, p in enumerate(points)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_EXCEPTION)
                for f in done:
                    _collect(f, futures[f], results, failures, bar)
                if failures:
                    for f in pending:
                        f.cancel()
                    for f in wait(pending).done:  # the points already running finish
                        if not f.cancelled():
                            _collect(f, futures[f], results, failures, bar)
                    break
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    return results, failures


def _collect(future, index, results, failures, bar):
    err = future.exception()
    if err is None:
        results[index] = future.result()
        bar.update()
    else:
        failures[index] = err


def _on_dask(client, fn, points, bar):
    from distributed import as_completed

    futures = client.map(fn, points, pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    results: dict[int, Any] = {}
    failures: dict[int, BaseException] = {}
    for f in as_completed(futures):
        if f.status == "error":
            failures[index[f.key]] = f.exception()
            break
        results[index[f.key]] = f.result()
        bar.update()
    if failures:
        client.cancel([f for f in futures if not f.done()])
        for i, f in enumerate(futures):
            if i not in results and f.status == "finished":
                results[i] = f.result()
    return results, failures


class _Progress:
    """Progress on stderr after `_PROGRESS_DELAY` s: tqdm if installed, else a counter."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done = total, enabled, 0
        self.t0 = self.shown = time.monotonic()
        self.printed = False
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:
                self.bar = tqdm(total=total, delay=_PROGRESS_DELAY, file=sys.stderr,
                                desc="sweep", unit="point")

    def update(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
            return
        now = time.monotonic()
        if self.enabled and now - self.t0 >= _PROGRESS_DELAY and (
                now - self.shown >= 0.5 or self.done == self.total):
            self.shown = now
            print(f"\rsweep: {self.done}/{self.total} points, {now - self.t0:.0f} s", end="",
                  file=sys.stderr, flush=True)
            self.printed = True

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.printed:
            print(file=sys.stderr, flush=True)
