"""Where a library build's tasks run: in this process, a local process pool, or Ray.

All three take the same :class:`stepstone.trajopt.build_tasks.GaitTask` objects and return
the same :class:`~stepstone.trajopt.build_tasks.TaskResult` objects; each worker builds the
NLP once (:class:`~stepstone.trajopt.build_tasks.GaitWorker`).  The interface is three
calls: ``free_slots()``, ``submit(task)`` and ``next_result()`` (blocks until a task ends).
"""

from __future__ import annotations

import multiprocessing
import os
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

from stepstone.errors import ConfigError, StepstoneError
from stepstone.trajopt.build_tasks import GaitTask, GaitWorker, TaskResult
from stepstone.trajopt.layout import TrotNlpConfig

EXECUTORS: tuple[str, ...] = ("local", "ray")


class Executor(Protocol):
    """Runs gait tasks (module docstring)."""

    workers: int

    def free_slots(self) -> int: ...

    def submit(self, task: GaitTask) -> None: ...

    def next_result(self) -> TaskResult: ...

    def close(self) -> None: ...


class InlineExecutor:
    """One worker in this process (``--workers 1``; tests): a task runs when it is submitted."""

    def __init__(self, config: TrotNlpConfig) -> None:
        self.workers = 1
        self._worker = GaitWorker(config)
        self._done: deque[TaskResult] = deque()

    def free_slots(self) -> int:
        return 1 - len(self._done)

    def submit(self, task: GaitTask) -> None:
        self._done.append(self._worker.run(task))

    def next_result(self) -> TaskResult:
        return self._done.popleft()

    def close(self) -> None:
        self._done.clear()


_PROCESS_WORKER: GaitWorker | None = None


def _init_process(config: TrotNlpConfig) -> None:
    global _PROCESS_WORKER
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"  # one core per worker: BLAS threads only fight each other
    _PROCESS_WORKER = GaitWorker(config)


def _run_in_process(task: GaitTask) -> TaskResult:
    if _PROCESS_WORKER is None:
        raise StepstoneError("library build worker was not initialised")
    return _PROCESS_WORKER.run(task)


class LocalExecutor:
    """A pool of ``workers`` processes (spawned, so no lock or thread of this process is
    inherited), each with its own NLP."""

    def __init__(self, config: TrotNlpConfig, workers: int) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_process,
            initargs=(config,),
        )
        self._running: set[Future[TaskResult]] = set()

    def free_slots(self) -> int:
        return self.workers - len(self._running)

    def submit(self, task: GaitTask) -> None:
        self._running.add(self._pool.submit(_run_in_process, task))

    def next_result(self) -> TaskResult:
        done, _ = wait(self._running, return_when=FIRST_COMPLETED)
        fut = next(iter(done))
        self._running.discard(fut)
        return fut.result()

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class RayExecutor:
    """``workers`` Ray actors, each holding an NLP; ``address`` as for ``ray.init``
    (None: start or join a local Ray)."""

    def __init__(self, config: TrotNlpConfig, workers: int, address: str | None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ConfigError("--executor ray needs Ray: pip install 'stepstone[cluster]'") from exc
        self._ray = ray
        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        actor = ray.remote(num_cpus=1)(GaitWorker)
        self.workers = workers
        self._idle: list[Any] = [actor.remote(config) for _ in range(workers)]
        self._running: dict[Any, Any] = {}

    def free_slots(self) -> int:
        return len(self._idle)

    def submit(self, task: GaitTask) -> None:
        a = self._idle.pop()
        self._running[a.run.remote(task)] = a

    def next_result(self) -> TaskResult:
        ready, _ = self._ray.wait(list(self._running), num_returns=1)
        ref = ready[0]
        self._idle.append(self._running.pop(ref))
        result: TaskResult = self._ray.get(ref)
        return result

    def close(self) -> None:
        for a in self._idle + list(self._running.values()):
            self._ray.kill(a)
        self._idle, self._running = [], {}


def make_executor(
    name: str, config: TrotNlpConfig, workers: int, address: str | None = None
) -> Executor:
    """``local`` (``workers`` = 1 runs in this process) or ``ray``."""
    if workers < 1:
        raise ConfigError(f"workers={workers}: need at least 1")
    if name == "local":
        return InlineExecutor(config) if workers == 1 else LocalExecutor(config, workers)
    if name == "ray":
        return RayExecutor(config, workers, address)
    raise ConfigError(f"executor={name!r}: choose one of {EXECUTORS}")
