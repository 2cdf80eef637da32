"""Running many experiments: in this process, in a process pool, or as Ray tasks.

Every executor calls :func:`towelsim.runs.experiment.run_experiment` once per spec and yields
``(spec, result or exception)`` as experiments finish. Each experiment is seeded by its
spec alone (``towelsim.runs.study``), so all executors give the same results.

* ``serial`` (``--workers 1``): in this process.
* ``process``: a pool of ``workers`` processes (``spawn``, so no MuJoCo or GL state is
  inherited through ``fork``); tries are reported through a queue for the progress bar.
* ``ray``: one Ray task per experiment (``pip install 'towelsim[ray]'``), on a running
  cluster if ``ray.init`` finds one, else on this machine. Tasks write their checkpoints
  and the try log into the run directory, so for resuming a run spread over several
  machines that directory must be on a shared file system. Progress is reported per
  finished experiment.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import queue as queue_module
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from towelsim.errors import ConfigError
from towelsim.runs.experiment import run_experiment
from towelsim.runs.study import ExperimentSpec

EXECUTORS = ("process", "ray")


def default_workers() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class _Direct:
    """A ``queue``-like object that hands every item to a callback at once."""

    def __init__(self, callback: Callable):
        self.callback = callback

    def put(self, item) -> None:
        self.callback(item)


def run_all(
    specs: list[ExperimentSpec],
    run_dir: Path,
    workers: int = 1,
    executor: str = "process",
    on_try: Callable | None = None,
    deadline: float | None = None,
) -> Iterator[tuple[ExperimentSpec, object]]:
    """Run every spec; yields ``(spec, ExperimentResult | Exception)`` as each ends.

    ``on_try((experiment key, record))`` is called in this process for every try (per
    experiment only with Ray). After ``deadline`` (``time.time()``) no try starts: the
    experiments still running or not begun yield :class:`~towelsim.errors.RunStopped`.
    """
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; choose from {EXECUTORS}")
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {workers}")
    if executor == "ray":
        return _ray(specs, run_dir, on_try, deadline)
    if workers == 1 or len(specs) <= 1:
        return _serial(specs, run_dir, on_try, deadline)
    return _pool(specs, run_dir, workers, on_try, deadline)


def _serial(specs, run_dir, on_try, deadline):
    report = _Direct(on_try) if on_try else None
    for spec in specs:
        try:
            yield spec, run_experiment(spec, run_dir, report, deadline)
        except Exception as err:  # noqa: BLE001 - reported per experiment, the run goes on
            yield spec, err


def _pool(specs, run_dir, workers, on_try, deadline):
    from multiprocessing.managers import SyncManager

    context = multiprocessing.get_context("spawn")
    manager = SyncManager(ctx=context)
    manager.start(initializer=watch_parent)  # the queue's server dies with us, too
    try:
        tries = manager.Queue()
        pool = concurrent.futures.ProcessPoolExecutor(
            min(workers, len(specs)), context, initializer=watch_parent
        )
        with pool:
            futures = {pool.submit(run_experiment, s, run_dir, tries, deadline): s for s in specs}
            pending = set(futures)
            try:
                while pending:
                    done, pending = concurrent.futures.wait(pending, timeout=0.5)
                    _drain(tries, on_try)
                    for future in done:
                        yield futures[future], _outcome(future)
                _drain(tries, on_try)
            except BaseException:  # Ctrl-C, an error in on_try, the generator closed
                # leaving ``with pool`` would wait for every queued experiment: cancel them
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    finally:
        manager.shutdown()


def watch_parent(interval: float = 0.5) -> None:
    """In a pool worker: exit at once when the parent process is gone (killed), so no
    orphan keeps writing into a run directory that a restarted run is resuming."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        while parent.is_alive():
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="towelsim-watch-parent", daemon=True).start()


def map_unordered(fn: Callable, jobs: list[tuple], workers: int) -> Iterator:
    """``fn(*job)`` for each job, results as they finish: in this process for one worker
    (or one job), else in a ``spawn`` pool whose workers exit with their parent
    (:func:`watch_parent`). ``fn`` must be importable (a module-level function)."""
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            yield fn(*job)
        return
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=watch_parent
    ) as pool:
        futures = [pool.submit(fn, *job) for job in jobs]
        for f in concurrent.futures.as_completed(futures):
            yield f.result()


def _drain(tries, on_try) -> None:
    while True:
        try:
            item = tries.get_nowait()
        except queue_module.Empty:
            return
        if on_try is not None:
            on_try(item)


def _outcome(future):
    try:
        return future.result()
    except Exception as err:  # noqa: BLE001
        return err


def _ray(specs, run_dir, on_try, deadline):
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--executor ray needs Ray: pip install 'towelsim[ray]' (or pip install ray)"
        ) from None
    if not ray.is_initialized():
        ray.init(ignore_reinit_error=True, log_to_driver=False)
    task = ray.remote(run_experiment)
    refs = {task.remote(s, str(run_dir), None, deadline): s for s in specs}
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        spec = refs[done[0]]
        try:
            result = ray.get(done[0])
        except Exception as err:  # noqa: BLE001
            yield spec, err
            continue
        if on_try is not None:
            for record in result.records:
                on_try((spec.key, record))
        yield spec, result
