"""The renderers' worker pool: HW2_WORKERS, bad counts named, results in job order on any number of workers."""

import operator

import pytest

from hw2lib.datasets.workers import default_workers, worker_pool


def test_hw2_workers_sets_the_count_and_a_bad_value_is_named(monkeypatch):
    monkeypatch.setenv("HW2_WORKERS", "3")
    assert default_workers() == 3
    monkeypatch.setenv("HW2_WORKERS", "two")
    with pytest.raises(ValueError, match="HW2_WORKERS='two'"):
        default_workers()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"), worker_pool(bad):
            pass


def test_two_workers_map_in_job_order_as_one_does():
    jobs = list(range(40))
    with worker_pool(1) as one, worker_pool(2) as two:
        assert list(two(operator.neg, jobs)) == list(one(operator.neg, jobs)) == [-j for j in jobs]
