"""stepstone.parallel: one executor (in-process, local process pool, Ray) and resumable results.

Generic over the task type; used by the library build (:mod:`stepstone.trajopt.build`)
and by evaluation campaigns.  Imports only the standard library and
:mod:`stepstone.errors` (Ray only when asked for).

- A **task** is a picklable value (with a stable string ``key`` if its result is stored);
  a **worker** maps task → result and is built once per process or Ray actor by a
  picklable **factory** (e.g. ``functools.partial(MyWorker, config)``).
- :func:`make_executor` (``"local"`` or ``"ray"``, ``workers``, ``address``) returns an
  :class:`Executor`: in this process for ``local`` with 1 worker, a pool of spawned
  processes for more, Ray actors for ``ray``.  ``map_unordered(tasks)`` yields
  ``(task, result)`` as each finishes; ``free_slots`` / ``submit`` / ``next_result`` let
  a caller pick each task from the results so far.  The same worker code runs everywhere,
  with one BLAS thread per worker, so the results do not depend on the executor or the
  number of workers (in-process too, if the program calls :func:`one_blas_thread` first).
- :class:`ResultStore` keeps one file per finished item (atomic writes) and a
  ``manifest.json`` of the configuration; a store made for another configuration is
  refused (:class:`ManifestMismatchError`, naming each differing field), an unreadable item
  file is an error naming it (:class:`CorruptResultError`; delete it to recompute).
- :func:`run_resumable` (tasks, store, executor) runs only the tasks missing from the store
  and saves each result as it arrives, so a run killed at any moment resumes losing nothing.

Example::

    store = ResultStore(out / "campaign", {"seed": 7, "trials": 100}, JsonCodec(), "trials")
    with make_executor("local", functools.partial(TrialWorker, cfg), workers=8) as ex:
        for done in run_resumable(trials, store, ex):
            print(done.task.key, done.result, "(resumed)" if done.resumed else "")
"""

from stepstone.parallel.executors import (
    EXECUTORS,
    Executor,
    InProcessExecutor,
    LocalPoolExecutor,
    WorkerFactory,
    make_executor,
    one_blas_thread,
)
from stepstone.parallel.ray_actors import RayExecutor
from stepstone.parallel.resume import Outcome, run_resumable, task_key
from stepstone.parallel.store import (
    Codec,
    CorruptResultError,
    JsonCodec,
    ManifestMismatchError,
    ResultStore,
    ResultStoreError,
    manifest_diff,
    write_atomic,
)

__all__ = [
    "EXECUTORS",
    "Codec",
    "CorruptResultError",
    "Executor",
    "InProcessExecutor",
    "JsonCodec",
    "LocalPoolExecutor",
    "ManifestMismatchError",
    "Outcome",
    "RayExecutor",
    "ResultStore",
    "ResultStoreError",
    "WorkerFactory",
    "make_executor",
    "manifest_diff",
    "one_blas_thread",
    "run_resumable",
    "task_key",
    "write_atomic",
]
