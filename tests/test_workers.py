"""Jobs over spawned workers: results, errors, a dead worker and an early stop."""

import multiprocessing
import os
import time

import pytest

from evar.workers import WorkerDiedError, unordered


@pytest.mark.parametrize("workers", [1, 2])
def test_every_job_returns_its_result(workers):
    assert sorted(unordered(abs, [-3, 1, -2, 5], workers)) == [1, 2, 3, 5]


def test_in_process_keeps_the_order():
    assert list(unordered(str, [3, 1, 2], 1)) == ["3", "1", "2"]


def test_a_jobs_exception_reaches_the_caller():
    with pytest.raises(ValueError, match="invalid literal"):
        list(unordered(int, ["1", "x"], 2))
    assert multiprocessing.active_children() == []


def test_a_dead_worker_is_an_error_not_a_hang():
    with pytest.raises(WorkerDiedError, match="fewer workers than 2"):
        list(unordered(os._exit, [1, 1], 2))  # a worker that exits returns nothing
    assert multiprocessing.active_children() == []


def test_stopping_early_ends_the_running_jobs():
    results = unordered(time.sleep, [0, 60, 60], 2)
    next(results)
    start = time.monotonic()
    results.close()  # as an interrupt would: the 60 s sleeps do not run on
    assert time.monotonic() - start < 10
    assert multiprocessing.active_children() == []
