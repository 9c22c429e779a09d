"""sweep: results in order, failures named with the partial results, processes and dask."""

import time

import pytest

import hybrid
from hybrid import SweepError, sweep
from hybrid import _sweep as sweep_module


def _square(x):
    time.sleep(0.02 * (x % 3))  # finishing out of order
    return x * x


def _fails_at_five(x):
    if x == 5:
        raise ZeroDivisionError("no orbit at this point")
    return x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_back_in_the_order_of_the_points(workers):
    assert sweep(_square, range(12), workers=workers, progress=False) == [
        x * x for x in range(12)]


def test_points_may_be_any_iterable():
    assert sweep(_square, (x for x in (3, 1, 2)), workers=2, progress=False) == [9, 1, 4]


def test_an_empty_sweep_returns_an_empty_list():
    assert sweep(_square, [], progress=False) == []


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failure_names_the_point_and_chains_the_cause(workers):
    with pytest.raises(SweepError, match=r"`fn` raised for point 5 \(5\): ZeroDivisionError: "
                                         r"no orbit at this point") as info:
        sweep(_fails_at_five, range(10), workers=workers, progress=False)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert (info.value.index, info.value.point) == (5, 5)
    assert isinstance(info.value, hybrid.HybridError)


@pytest.mark.parametrize("workers", [1, 2])
def test_results_computed_before_a_failure_are_kept(workers):
    with pytest.raises(SweepError) as info:
        sweep(_fails_at_five, range(10), workers=workers, progress=False)
    results = info.value.results
    assert set(range(5)) <= set(results) and 5 not in results
    assert all(results[i] == i * i for i in results)


def test_a_function_that_does_not_pickle_is_rejected_before_any_work():
    with pytest.raises(ValueError, match="`fn` must pickle to run in other processes"):
        sweep(lambda x: x, range(3), workers=2, progress=False)


def test_in_process_a_closure_is_fine():
    k = 3
    assert sweep(lambda x: k * x, range(3), workers=1, progress=False) == [0, 3, 6]


@pytest.mark.parametrize("workers, match", [(0, "`workers` must be"), (1.5, "`workers` must be")])
def test_bad_workers_are_rejected(workers, match):
    with pytest.raises(ValueError, match=match):
        sweep(_square, range(3), workers=workers)


def test_fn_must_be_callable():
    with pytest.raises(ValueError, match="`fn` must be callable"):
        sweep(3, range(3))


def test_progress_falls_back_to_a_counter_on_stderr(monkeypatch, capsys):
    monkeypatch.setattr(sweep_module, "_PROGRESS_DELAY", 0.0)
    monkeypatch.setitem(__import__("sys").modules, "tqdm", None)  # as if not installed
    sweep(_square, range(3), workers=1, progress=True)
    assert "sweep: 3/3 points" in capsys.readouterr().err


def test_no_progress_is_printed_when_disabled(monkeypatch, capsys):
    monkeypatch.setattr(sweep_module, "_PROGRESS_DELAY", 0.0)
    sweep(_square, range(3), workers=1, progress=False)
    assert capsys.readouterr().err == ""


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2,
                            dashboard_address=None) as client:
        yield client


def test_a_dask_client_returns_the_results_in_order(dask_client):
    assert sweep(_square, range(8), client=dask_client, progress=False) == [
        x * x for x in range(8)]


def test_a_dask_failure_names_the_point(dask_client):
    with pytest.raises(SweepError, match=r"point 5 \(5\): ZeroDivisionError") as info:
        sweep(_fails_at_five, range(10), client=dask_client, progress=False)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert all(info.value.results[i] == i * i for i in info.value.results)
