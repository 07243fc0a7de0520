"""The studies' one executor (harness.run.tasks): every call once, its result at its index,
the same in worker processes as in this one. Ray: tests/run/test_ray.py (robustness sweeps)."""

import math
import os

import pytest

from harness.run import tasks

CALLS = [(n, 3) for n in range(12)]
EXPECTED = [math.comb(n, 3) for n in range(12)]


def test_worker_processes_give_the_results_of_this_process_in_order():
    assert tasks.ordered(math.comb, CALLS, workers=2) == EXPECTED
    assert tasks.ordered(math.comb, CALLS, workers=1) == EXPECTED


def test_every_call_is_made_once_and_reported_with_its_index():
    seen = sorted(i for i, _ in tasks.map_tasks(math.comb, CALLS, workers=2))
    assert seen == list(range(len(CALLS)))


def test_local_tasks_run_in_worker_processes_unless_one_worker_suffices():
    assert os.getpid() not in set(tasks.ordered(os.getpid, [()] * 4, workers=2))
    assert tasks.ordered(os.getpid, [()] * 3, workers=1) == [os.getpid()] * 3
    assert tasks.ordered(os.getpid, [()], workers=4) == [os.getpid()]  # one call: no pool


def test_no_calls_and_an_unknown_executor():
    assert list(tasks.map_tasks(math.comb, [])) == []
    with pytest.raises(ValueError, match="executor 'slurm'"):
        list(tasks.map_tasks(math.comb, CALLS, executor="slurm"))
