"""The Ray executor: ``workers`` actors on a Ray cluster (or a local Ray), each with a worker.

Ray is optional (``pip install 'stepstone[cluster]'``) and imported only when this
executor is made (:func:`stepstone.parallel.make_executor` with ``"ray"``).
"""

from __future__ import annotations

import pickle
from typing import Any

from stepstone.errors import ConfigError, StepstoneError
from stepstone.parallel.executors import (
    Executor,
    R,
    T,
    WorkerFactory,
    check_free_slot,
    one_blas_thread,
    pickle_factory,
)


class _RayHost:
    """A Ray actor holding one worker."""

    def __init__(self, factory: bytes) -> None:
        one_blas_thread()
        self.worker = pickle.loads(factory)()

    def run(self, task: Any) -> Any:
        return self.worker(task)


class RayExecutor(Executor[T, R]):
    """``workers`` Ray actors (one CPU each), each holding a worker; ``address`` as for
    ``ray.init`` (None: join the running Ray, or start a local one).  The worker's code
    must be importable on every node (``pip install`` the project there)."""

    def __init__(
        self, factory: WorkerFactory[T, R], workers: int, address: str | None = None
    ) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ConfigError("--executor ray needs Ray: pip install 'stepstone[cluster]'") from exc
        self._ray = ray
        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        self._actor = ray.remote(num_cpus=1)(_RayHost)
        self._factory = pickle_factory(factory)
        self.workers = workers
        self._idle: list[Any] = []
        self._started = 0
        self._running: dict[Any, tuple[Any, T]] = {}

    def free_slots(self) -> int:
        return self.workers - len(self._running)

    @property
    def running(self) -> int:
        return len(self._running)

    def submit(self, task: T) -> None:
        check_free_slot(self)
        if not self._idle:  # actors are started on demand, up to `workers`
            self._idle.append(self._actor.remote(self._factory))
            self._started += 1
        actor = self._idle.pop()
        self._running[actor.run.remote(task)] = (actor, task)

    def next_result(self) -> tuple[T, R]:
        if not self._running:
            raise StepstoneError("next_result with no task submitted")
        ready, _ = self._ray.wait(list(self._running), num_returns=1)
        actor, task = self._running.pop(ready[0])
        self._idle.append(actor)
        result: R = self._ray.get(ready[0])
        return task, result

    def close(self) -> None:
        for actor in self._idle + [a for a, _ in self._running.values()]:
            self._ray.kill(actor)
        self._idle, self._running = [], {}
