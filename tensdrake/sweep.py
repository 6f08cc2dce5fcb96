"""One sweep runner for the whole project: ``run_sweep(fn, tasks)`` -> ``[fn(t) for t in tasks]``, in parallel.

Placement over structures and operating points, synthesis over seeds, fault campaigns: each is a list
of independent tasks and one function. ``run_sweep`` runs them on a ``concurrent.futures.Executor``:

* by default a local process pool (``ProcessPoolExecutor``, ``max_workers`` processes, the CPU count
  if ``None``), started with the ``spawn`` method: a forked child of a process that already runs
  threads (Drake, numba, dask, BLAS) can deadlock, and Python 3.14 stops forking by default anyway.
  ``fn`` and the tasks must therefore be picklable: a module-level function of an importable module
  (a function defined in a notebook or in ``python -c`` cannot reach a spawned process; run those with
  ``executor=SerialExecutor()`` or on dask, which pickles functions by value);
* ``scheduler="tcp://host:8786"``: a ``dask.distributed`` cluster (a ``Client`` is opened for the
  sweep and closed after it; needs the ``dask[distributed]`` package, in the ``test`` extra);
* ``executor=...``: any ``concurrent.futures.Executor`` you own (it is not shut down), a
  ``distributed.Client`` (its ``get_executor()`` is used), or :class:`SerialExecutor` (in this
  process, one task after the other: for debugging, for tiny sweeps, and where pickling is impossible).

Results come back **in the order of** ``tasks`` whatever order they finish in. A progress bar (tqdm,
on stderr) counts finished tasks; ``progress=False`` hides it. If a task raises, the sweep stops
(tasks not yet started are cancelled) and :class:`SweepError` names the task by index and value, with
the original exception as its ``__cause__`` (and ``.index``, ``.task`` attributes).

Example::

    from tensdrake.sweep import run_sweep
    results = run_sweep(solve_one, [(name, n) for name in structures for n in range(1, 16)],
                        max_workers=2, desc="placement")
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import threading
from typing import Any, Callable, Iterable

from tqdm.auto import tqdm

from .errors import TensdrakeError

__all__ = ["run_sweep", "SweepError", "SerialExecutor"]


class SweepError(RuntimeError):
    """A task of a sweep raised. ``index`` and ``task`` say which; ``__cause__`` is the task's exception.

    Args:
        index: the task's position in the sweep (0-based).
        task: the task that raised (its repr, cut to 120 characters, goes into the message).
        cause: the exception the task raised.
    """

    def __init__(self, index: int, task: Any, cause: BaseException):
        text = repr(task)
        if len(text) > 120:
            text = text[:117] + "..."
        super().__init__(f"task {index} ({text}) failed: {type(cause).__name__}: {cause}")
        self.index = index
        self.task = task


class SerialExecutor(cf.Executor):
    """A ``concurrent.futures.Executor`` that runs each task in this process when it is submitted."""

    def __init__(self):
        self._lock = threading.Lock()
        self._shutdown = False

    def submit(self, fn, /, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` now, in this process.

        Args:
            fn: the callable.
            *args: its positional arguments.
            **kwargs: its keyword arguments.

        Returns:
            A finished ``concurrent.futures.Future`` holding the result or the exception raised.

        Raises:
            RuntimeError: the executor was shut down.
        """
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit to a SerialExecutor after shutdown")
        future: cf.Future = cf.Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001 - handed to the future, like a pool would
            future.set_exception(e)
        return future

    def shutdown(self, wait=True, *, cancel_futures=False):
        """Refuse further tasks (every submitted task has already run).

        Args:
            wait: accepted for the ``Executor`` interface; nothing is pending.
            cancel_futures: accepted for the ``Executor`` interface; nothing is pending.
        """
        with self._lock:
            self._shutdown = True


def _as_executor(executor):
    """Any concurrent.futures.Executor as is; a dask Client through its concurrent.futures face."""
    if isinstance(executor, cf.Executor):
        return executor
    if hasattr(executor, "get_executor") and hasattr(executor, "scheduler_info"):   # distributed.Client
        return executor.get_executor()
    raise TypeError(f"executor must be a concurrent.futures.Executor or a dask.distributed Client "
                    f"(got {type(executor).__name__})")


def run_sweep(fn: Callable[[Any], Any], tasks: Iterable[Any], *, executor=None, scheduler: str | None = None,
              max_workers: int | None = None, progress: bool = True, desc: str | None = None) -> list:
    """``[fn(task) for task in tasks]``, run in parallel, in input order (see the module docstring).

    Args:
        fn: the function of one task; picklable (a module-level function) for a process pool.
        tasks: the tasks, each passed to ``fn`` alone.
        executor: a ``concurrent.futures.Executor`` or a dask ``Client`` to run on (left running).
        scheduler: a dask scheduler address (``tcp://host:8786``); a Client is opened and closed here.
        max_workers: with neither of the above, the processes of the spawned pool (default: the CPU
            count, at most one per task).
        progress: show a tqdm bar on stderr.
        desc: the bar's label.

    Returns:
        ``fn``'s results, in the order of ``tasks``.

    Raises:
        SweepError: a task raised; it names the task by index and value, the task's exception is its
            ``__cause__``.
        TensdrakeError: both an executor and a scheduler given, or ``max_workers`` not a positive integer.
    """
    tasks = list(tasks)
    if executor is not None and scheduler is not None:
        raise TensdrakeError("a sweep runs on an executor or on a scheduler address, not both")
    if max_workers is not None and (isinstance(max_workers, bool) or not isinstance(max_workers, int)
                                    or max_workers < 1):
        raise TensdrakeError(f"the number of worker processes must be a positive integer (got {max_workers!r})")
    if not tasks:
        return []
    owned = []   # what this call opened and must close
    if executor is not None:
        pool = _as_executor(executor)
    elif scheduler is not None:
        try:
            from distributed import Client  # noqa: PLC0415 - optional (the test extra): only for a scheduler
        except ImportError as e:
            raise ImportError("run_sweep(scheduler=...) needs dask.distributed: pip install 'dask[distributed]'") from e
        client = Client(scheduler)
        owned.append(client)
        pool = client.get_executor()
    else:
        workers = min(max_workers or multiprocessing.cpu_count(), len(tasks))
        pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
        owned.append(pool)
    futures: dict[cf.Future, int] = {}
    results: list = [None] * len(tasks)
    try:
        for i, task in enumerate(tasks):
            futures[pool.submit(fn, task)] = i
        with tqdm(total=len(tasks), desc=desc, disable=not progress, unit="task") as bar:
            for future in cf.as_completed(futures):
                i = futures[future]
                error = future.exception()
                if error is not None:
                    for other in futures:
                        other.cancel()
                    raise SweepError(i, tasks[i], error) from error
                results[i] = future.result()
                bar.update(1)
    finally:
        for thing in reversed(owned):
            if isinstance(thing, cf.Executor):
                thing.shutdown(wait=True, cancel_futures=True)
            else:
                thing.close()
    return results
