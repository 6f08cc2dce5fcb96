"""The sweep runner: input order kept, failures named, the same answers on every executor.

Worker functions are module level so that a spawned process can import them (tensdrake.sweep's
docstring). The dask cluster is in-process (``processes=False``): it exercises the Client path and
the scheduler-address path without starting worker processes (~1 s).
"""

import time

import pytest

from tensdrake.sweep import SerialExecutor, SweepError, run_sweep


def _slow_square(x):
    time.sleep(0.05 * (3 - x % 4))   # later tasks finish first: order must come from the runner
    return x * x


def _fails_on_three(x):
    if x == 3:
        raise ValueError("three is bad")
    return x


def test_process_pool_keeps_input_order():
    tasks = list(range(8))
    assert run_sweep(_slow_square, tasks, max_workers=2, progress=False) == [x * x for x in tasks]


def test_failure_names_the_task_and_keeps_the_cause():
    with pytest.raises(SweepError, match=r"task 3 \(3\) failed: ValueError: three is bad") as info:
        run_sweep(_fails_on_three, range(6), max_workers=2, progress=False)
    assert info.value.index == 3 and info.value.task == 3
    assert isinstance(info.value.__cause__, ValueError)


def test_serial_executor_runs_closures_in_process():
    offset = 10
    assert run_sweep(lambda x: x + offset, [1, 2, 3], executor=SerialExecutor(), progress=False) == [11, 12, 13]
    with pytest.raises(SweepError, match="task 1"):
        run_sweep(lambda x: 1 / (x - 2), [1, 2], executor=SerialExecutor(), progress=False)


def test_bad_arguments_and_empty_sweep():
    assert run_sweep(_slow_square, [], progress=False) == []
    with pytest.raises(ValueError, match="not both"):
        run_sweep(_slow_square, [1], executor=SerialExecutor(), scheduler="tcp://nowhere:1")
    with pytest.raises(ValueError, match="worker processes"):
        run_sweep(_slow_square, [1], max_workers=0)
    with pytest.raises(TypeError, match="Executor"):
        run_sweep(_slow_square, [1], executor=object())


def test_progress_bar_counts_tasks(capsys):
    run_sweep(_slow_square, [0, 1, 2], executor=SerialExecutor(), progress=True, desc="squares")
    err = capsys.readouterr().err
    assert "squares" in err and "3/3" in err


def test_local_dask_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        tasks = list(range(6))
        # by scheduler address (the runner opens and closes its own Client)
        assert run_sweep(_slow_square, tasks, scheduler=cluster.scheduler_address, progress=False) == [x * x for x in tasks]
        with distributed.Client(cluster) as client:
            # a Client passed as the executor; functions travel by value on dask, closures too
            k = 2
            assert run_sweep(lambda x: k * x, tasks, executor=client, progress=False) == [k * x for x in tasks]
            with pytest.raises(SweepError, match="task 3") as info:
                run_sweep(_fails_on_three, tasks, executor=client, progress=False)
            assert isinstance(info.value.__cause__, ValueError)
