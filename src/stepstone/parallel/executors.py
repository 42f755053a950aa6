"""Executors: run tasks on workers in this process, in a local process pool, or on Ray actors.

A *task* is any picklable value; a *worker* is a callable task → result, built once per
process (or actor) by calling a picklable *factory* with no arguments (a class, a
:func:`functools.partial` of one, a module-level function).  All three executors run the
same worker code on the same tasks, so they return the same results; only where and how
many at a time differ.

The interface (:class:`Executor`) is four calls — ``free_slots()``, ``submit(task)``,
``next_result()`` (blocks until a submitted task ends, returns ``(task, result)``) and
``close()`` — which lets a caller choose each task from the results so far (the library
build's continuation), plus :meth:`Executor.map_unordered`, which keeps every worker busy
with a fixed list of tasks and yields ``(task, result)`` as each one finishes.  A worker's
exception is raised from ``next_result`` (and so from ``map_unordered``).

Workers are built lazily: on the first task of each process or actor, so an executor with
nothing to do costs nothing.  Each process pool worker and Ray actor gets one BLAS thread
(:func:`one_blas_thread`, before the factory is unpickled): one task per core is the
parallelism, BLAS threads would only fight over the same cores, and a fixed thread count
keeps floating-point sums in one order, so results do not depend on the machine's cores.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, wait
from concurrent.futures import ProcessPoolExecutor as _ProcessPool
from contextlib import contextmanager
from types import TracebackType
from typing import Any, Generic, TypeVar

from stepstone.errors import ConfigError, StepstoneError, check_choice

T = TypeVar("T")
R = TypeVar("R")
#: Builds a worker (task → result); must pickle, as it travels to every process or actor.
WorkerFactory = Callable[[], Callable[[T], R]]
#: The executor names accepted by :func:`make_executor` (``--executor``).
EXECUTORS: tuple[str, ...] = ("local", "ray")
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class Executor(ABC, Generic[T, R]):
    """Runs tasks on ``workers`` workers (module docstring); a context manager that closes."""

    workers: int

    @abstractmethod
    def free_slots(self) -> int:
        """How many more tasks may be submitted now."""

    @property
    @abstractmethod
    def running(self) -> int:
        """Tasks submitted whose results have not been taken by :meth:`next_result`."""

    @abstractmethod
    def submit(self, task: T) -> None:
        """Start ``task`` (only while :meth:`free_slots` > 0)."""

    @abstractmethod
    def next_result(self) -> tuple[T, R]:
        """Wait for one submitted task to end: ``(task, result)``, or its exception."""

    @abstractmethod
    def close(self) -> None:
        """Stop the workers; tasks still running are abandoned."""

    def map_unordered(self, tasks: Iterable[T]) -> Iterator[tuple[T, R]]:
        """Run every task of ``tasks``, ``(task, result)`` yielded as each one finishes."""
        todo = iter(tasks)
        more = True
        while True:
            while more and self.free_slots() > 0:
                task = next(todo, _END)
                if task is _END:
                    more = False
                else:
                    self.submit(task)  # type: ignore[arg-type]
            if not self.running:
                return
            yield self.next_result()

    def __enter__(self) -> Executor[T, R]:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


_END = object()


def check_free_slot(executor: Executor[Any, Any]) -> None:
    """Raise unless ``executor`` may take another task now."""
    if executor.free_slots() <= 0:
        raise StepstoneError(f"submit with all {executor.workers} worker(s) busy")


def pickle_factory(factory: WorkerFactory[Any, Any]) -> bytes:
    """``factory`` pickled (to travel to each process or actor), or a ConfigError saying why not."""
    try:
        return pickle.dumps(factory)
    except Exception as exc:  # pickling raises several types (PicklingError, TypeError, ...)
        raise ConfigError(
            f"worker factory {factory!r} does not pickle ({exc}); use a module-level class or "
            "function, or a functools.partial of one"
        ) from exc


class InProcessExecutor(Executor[T, R]):
    """One worker in this process (``workers`` = 1; tests, debugging): a task runs when it
    is submitted, and its result (or exception) waits for :meth:`next_result`.  It runs
    with this process's BLAS threads: see :func:`one_blas_thread` for results bit-identical
    to the pool's."""

    def __init__(self, factory: WorkerFactory[T, R]) -> None:
        self.workers = 1
        self._factory = factory
        self._worker: Callable[[T], R] | None = None
        self._done: deque[tuple[T, R | None, BaseException | None]] = deque()

    def free_slots(self) -> int:
        return 1 - len(self._done)

    @property
    def running(self) -> int:
        return len(self._done)

    def submit(self, task: T) -> None:
        check_free_slot(self)
        try:
            if self._worker is None:
                self._worker = self._factory()
            self._done.append((task, self._worker(task), None))
        except Exception as exc:
            self._done.append((task, None, exc))

    def next_result(self) -> tuple[T, R]:
        if not self._done:
            raise StepstoneError("next_result with no task submitted")
        task, result, exc = self._done.popleft()
        if exc is not None:
            raise exc
        return task, result  # type: ignore[return-value]

    def close(self) -> None:
        self._done.clear()


#: This pool process's worker and the pickled factory it was built from.
_PROCESS_WORKER: tuple[bytes, Callable[[Any], Any]] | None = None


def one_blas_thread() -> None:
    """Ask BLAS / OpenMP libraries loaded from now on for one thread (``OPENBLAS_NUM_THREADS``,
    ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` = 1), as every pool process and Ray actor has.
    A library reads these when it loads, so a program running tasks in-process calls this
    first thing to get results bit-identical to the pool's: a multi-threaded BLAS sums in
    another order (IPOPT's linear solves differ in the last digits)."""
    for var in _THREAD_VARS:
        os.environ[var] = "1"


@contextmanager
def _one_blas_thread_for_children() -> Iterator[None]:
    """Processes started inside inherit one BLAS thread from their first instruction (so
    even libraries their ``__main__`` loads use one); this process's settings come back."""
    old = {var: os.environ.get(var) for var in _THREAD_VARS}
    one_blas_thread()
    try:
        yield
    finally:
        for var, value in old.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


def _watch_parent(parent_pid: int, period_s: float = 1.0) -> None:
    """Exit this pool process once its parent is gone (killed by SIGTERM or SIGKILL, its
    pool never shut down): an orphaned worker would otherwise wait for tasks for ever."""
    while True:
        time.sleep(period_s)
        if os.getppid() != parent_pid:
            os._exit(1)


def _init_pool_process(parent_pid: int) -> None:
    one_blas_thread()
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _run_in_process(factory: bytes, task: Any) -> Any:
    global _PROCESS_WORKER
    if _PROCESS_WORKER is None or _PROCESS_WORKER[0] != factory:
        _PROCESS_WORKER = (factory, pickle.loads(factory)())
    return _PROCESS_WORKER[1](task)


class LocalPoolExecutor(Executor[T, R]):
    """``workers`` local processes (spawned, so no lock or thread of this process is
    inherited), each with its own worker.  A worker process that dies (a crash in native
    code) raises :class:`concurrent.futures.process.BrokenProcessPool` from
    :meth:`next_result` rather than hanging; a worker whose parent dies without closing
    the pool (SIGTERM, SIGKILL) exits within a second of its current task."""

    def __init__(self, factory: WorkerFactory[T, R], workers: int) -> None:
        self.workers = workers
        self._factory = pickle_factory(factory)
        self._pool = _ProcessPool(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_pool_process,
            initargs=(os.getpid(),),
        )
        self._running: dict[Future[R], T] = {}

    def free_slots(self) -> int:
        return self.workers - len(self._running)

    @property
    def running(self) -> int:
        return len(self._running)

    def submit(self, task: T) -> None:
        check_free_slot(self)
        with _one_blas_thread_for_children():  # the pool starts its processes in submit
            self._running[self._pool.submit(_run_in_process, self._factory, task)] = task

    def next_result(self) -> tuple[T, R]:
        if not self._running:
            raise StepstoneError("next_result with no task submitted")
        done, _ = wait(self._running, return_when=FIRST_COMPLETED)
        fut = min(done, key=list(self._running).index)  # the earliest submitted of those done
        return self._running.pop(fut), fut.result()

    def close(self) -> None:
        if not self._running:
            self._pool.shutdown(wait=True)
            return
        # Python 3.11 has no public way to stop a busy worker; without this, a worker
        # would finish (and throw away) its task after an interrupted run.
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            p.terminate()
        self._running.clear()


def make_executor(
    name: str, factory: WorkerFactory[T, R], workers: int, address: str | None = None
) -> Executor[T, R]:
    """``local``: in this process if ``workers`` = 1, else a spawned process pool;
    ``ray``: ``workers`` actors on the Ray cluster at ``address`` (None: local Ray)."""
    check_choice("executor", name, EXECUTORS)
    if workers < 1:
        raise ConfigError(f"workers={workers}: need at least 1")
    if name == "ray":
        from stepstone.parallel.ray_actors import RayExecutor

        return RayExecutor(factory, workers, address)
    if address is not None:
        raise ConfigError(f"address={address!r} is for --executor ray, not {name}")
    return InProcessExecutor(factory) if workers == 1 else LocalPoolExecutor(factory, workers)
