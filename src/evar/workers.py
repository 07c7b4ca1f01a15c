"""Jobs spread over spawned worker processes, stopping with a clear error when one dies.

``multiprocessing.Pool`` waits forever for the result of a worker that was killed (the
kernel's out-of-memory killer, a stray ``kill -9``); :class:`~concurrent.futures.
ProcessPoolExecutor` notices and fails every pending job, which :func:`unordered` turns into
one :class:`WorkerDiedError` naming the likely cause and the fix.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import TypeVar

from evar.errors import EvarError

J = TypeVar("J")
R = TypeVar("R")


class WorkerDiedError(EvarError):
    """A worker process ended without returning its job's result."""


def unordered(function: Callable[[J], R], jobs: Iterable[J], workers: int, *,
              initializer: Callable[[], None] | None = None) -> Iterator[R]:
    """``function(job)`` for each job, in the order they finish, in ``workers`` spawned
    processes (each first runs ``initializer``); ``workers <= 1``: in this process, in order,
    without ``initializer``. A job's exception is raised here; the jobs not yet started are
    cancelled and those under way are waited for (their side effects, such as written
    parts, stay whole). An interrupt here (Ctrl-C, SIGTERM as ``KeyboardInterrupt``) or a
    consumer that stops early ends the workers at once. Raises :class:`WorkerDiedError`
    when a worker process dies."""
    if workers <= 1:
        yield from map(function, jobs)
        return
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=initializer)
    processes: list[multiprocessing.process.BaseProcess] = []
    try:
        pending: set[Future[R]] = {pool.submit(function, job) for job in jobs}
        processes = [p for p in multiprocessing.active_children() if p not in before]
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()
    except BrokenProcessPool:
        raise WorkerDiedError(
            f"a worker process died before returning its result (killed, often by the "
            f"out-of-memory killer: rerun with fewer workers than {workers})") from None
    except (KeyboardInterrupt, GeneratorExit):
        for process in processes:  # the executor has no public way to stop running jobs
            process.kill()  # SIGKILL: a job cannot ignore it
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
