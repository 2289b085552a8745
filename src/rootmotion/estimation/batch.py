"""Many files at once: each estimated by :func:`.streaming.estimate_file`, in worker processes.

A studio's folder is hundreds of clips, each a few seconds of model time, and one process
uses a core or two. Workers are forked from this process where the system can (Linux:
they start with the model already loaded, as torch's own data-loader workers do; a fresh
Python with torch takes 4 s here, as long as 50 short clips) and spawned elsewhere (each
then loads the model once), and take files one at a time; the
results come back in the inputs' order, and what is printed and written does not depend on
how many run at once, byte for byte: with more than one file, each file's network runs on
one thread in every mode (its float32 sums differ in the last digit between one thread and
two; one process on two threads was about 15 % faster than on one, two on one each nearly
twice as fast).
A bad file, or an output that cannot be written (no permission, a full disk), comes back as
its one-line error and the rest go on. Interrupted (Ctrl-C, or a SIGTERM to the parent),
every worker stops inside its write, which removes its part file, and exits without a word:
the parent alone says ``interrupted``. ``jobs`` is never more than the cores or the files.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import warnings
from typing import Any, Iterator, NamedTuple

from ..errors import InputWarning, RootmotionError, os_problem
from .options import EstimateOptions
from .streaming import Estimated, estimate_file

class Done(NamedTuple):
    """One file's outcome: what was written, or the one-line error that stopped it; and the
    one-line warnings it drew (:class:`~rootmotion.errors.InputWarning`), for the caller to
    print in the inputs' order whatever the worker."""

    source: str
    target: str
    estimated: Estimated | None
    error: str | None
    warnings: tuple[str, ...] = ()


def default_jobs() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def estimate_files(pairs: list[tuple[str, str]], model: Any, options: EstimateOptions, jobs: int = 1) -> Iterator[Done]:
    """:class:`Done` for each (source, target) of ``pairs``, in order, estimated by ``jobs``
    processes (1: this one). ``model``: a loaded estimator, or a name or path."""
    jobs = max(1, min(jobs, len(pairs), default_jobs()))
    threads = None if len(pairs) == 1 else 1  # see the module's docstring
    if jobs == 1:
        import torch

        before = torch.get_num_threads()
        _start_worker(model, options, threads, worker=False)
        try:
            yield from map(_estimate_one, pairs)
        finally:
            torch.set_num_threads(before)
        return
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    pool = multiprocessing.get_context(method).Pool(jobs, _start_worker, (model, options, threads))
    try:
        yield from pool.imap(_estimate_one, pairs)
        pool.close()
    except BaseException:
        pool.terminate()  # SIGTERM to every worker: each unwinds out of its write (see _start_worker)
        raise
    finally:
        pool.join()


_worker: dict[str, Any] = {}


def _start_worker(model: Any, options: EstimateOptions, threads: int | None, worker: bool = True) -> None:
    """Load the model for :func:`_estimate_one`, its network on ``threads`` (None: as they are)."""
    import torch

    from .estimate import resolve_estimator

    if threads is not None:
        torch.set_num_threads(threads)
    if worker:  # the parent decides when to stop; a SIGTERM unwinds a file's write like Ctrl-C
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, _interrupt)
        _worker["busy"] = False
    _worker["in_worker"] = worker
    _worker.update(estimator=resolve_estimator(model), options=options)


def _interrupt(signum, frame) -> None:
    if not _worker.get("busy"):
        os._exit(130)  # between files: nothing to unwind, and no traceback from the pool's loop
    raise KeyboardInterrupt


def _estimate_one(pair: tuple[str, str]) -> Done:
    source, target = pair
    _worker["busy"] = True
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InputWarning)
        try:
            os.makedirs(os.path.dirname(os.path.abspath(target)), exist_ok=True)
            done = Done(source, target, estimate_file(source, target, _worker["estimator"], _worker["options"]), None)
        except RootmotionError as error:
            done = Done(source, target, None, str(error))
        except OSError as error:
            done = Done(source, target, None, os_problem(error, target))
        except KeyboardInterrupt:
            if _worker.get("in_worker"):  # the write has unwound (its part file removed): stop without a traceback
                os._exit(130)
            raise
        finally:
            _worker["busy"] = False
    for other in caught:
        if not issubclass(other.category, InputWarning):
            warnings.warn_explicit(other.message, other.category, other.filename, other.lineno)
    return done._replace(warnings=tuple(dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, InputWarning))))
