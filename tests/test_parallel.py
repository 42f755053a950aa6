"""The shared executor and the resumable result store, on a toy task (a seeded numpy sum).

Small on purpose: at most 2 worker processes, tasks of microseconds (or a short sleep
where a run must be caught mid-way).
"""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stepstone.errors import ConfigError, StepstoneError
from stepstone.parallel import (
    CorruptResultError,
    Executor,
    InProcessExecutor,
    JsonCodec,
    LocalPoolExecutor,
    ManifestMismatchError,
    ResultStore,
    make_executor,
    run_resumable,
)

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Toy:
    """Sum of ``n`` standard normals from ``seed``, times the worker's scale."""

    key: str
    seed: int
    n: int = 1000
    sleep_s: float = 0.0
    fail: bool = False


class ToyWorker:
    def __init__(self, scale: float) -> None:
        self.scale = scale

    def __call__(self, task: Toy) -> dict[str, Any]:
        if task.fail:
            raise ValueError(f"task {task.key} failed on purpose")
        time.sleep(task.sleep_s)
        x = np.random.default_rng(task.seed).standard_normal(task.n)
        return {"key": task.key, "value": float(x.sum() * self.scale), "pid": os.getpid()}


def blas_threads_at_start() -> str | None:
    """OPENBLAS_NUM_THREADS as this process was started with (Linux; None elsewhere)."""
    try:
        env = Path("/proc/self/environ").read_bytes().split(b"\0")
    except OSError:
        return None
    return next((e[21:].decode() for e in env if e.startswith(b"OPENBLAS_NUM_THREADS=")), "")


class BlasProbe:
    def __call__(self, task: Toy) -> str | None:
        return blas_threads_at_start()


TASKS = [Toy(f"t{i:02d}", seed=100 + i) for i in range(6)]
MANIFEST = {"scale": 2.0, "tasks": [t.key for t in TASKS], "nested": {"n": 1000}}


def counting(scale: float = 2.0) -> tuple[Callable[[], ToyWorker], list[str]]:
    """An in-process worker factory that records every task it runs."""
    calls: list[str] = []

    class Counting(ToyWorker):
        def __call__(self, task: Toy) -> dict[str, Any]:
            calls.append(task.key)
            return super().__call__(task)

    return (lambda: Counting(scale)), calls


def values(results: dict[str, dict[str, Any]]) -> dict[str, float]:
    return {k: r["value"] for k, r in results.items()}


def test_the_pool_gives_the_in_process_results_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "7")
    with make_executor("local", BlasProbe, workers=2) as ex:
        started_with = {r for _, r in ex.map_unordered(TASKS[:2])}
    assert started_with <= {"1", None}  # pool processes start with one BLAS thread ...
    assert os.environ["OPENBLAS_NUM_THREADS"] == "7"  # ... and this process keeps its own
    factory = functools.partial(ToyWorker, 2.0)
    with make_executor("local", factory, workers=1) as ex:
        assert isinstance(ex, InProcessExecutor)
        inline = {t.key: r for t, r in ex.map_unordered(TASKS)}
    with make_executor("local", factory, workers=2) as ex:
        assert isinstance(ex, LocalPoolExecutor)
        pooled = {t.key: r for t, r in ex.map_unordered(TASKS)}
    assert set(pooled) == {t.key for t in TASKS}
    assert values(pooled) == values(inline)  # bit for bit
    assert {r["pid"] for r in inline.values()} == {os.getpid()}
    assert os.getpid() not in {r["pid"] for r in pooled.values()}


def _submit_and_collect(ex: Executor[Toy, dict[str, Any]]) -> None:
    """free_slots/submit/next_result: fill the slots, take one, submit again."""
    assert ex.free_slots() == ex.workers and ex.running == 0
    for t in TASKS[: ex.workers]:
        ex.submit(t)
    assert ex.free_slots() == 0
    with pytest.raises(StepstoneError, match="busy"):
        ex.submit(TASKS[-1])
    task, result = ex.next_result()
    assert result["key"] == task.key and ex.free_slots() == 1
    ex.submit(Toy("bad", seed=0, fail=True))
    seen = {task.key}
    with pytest.raises(ValueError, match="on purpose"):  # the worker's own exception
        while ex.running:
            seen.add(ex.next_result()[0].key)
    while ex.running:
        seen.add(ex.next_result()[0].key)
    assert seen == {t.key for t in TASKS[: ex.workers]}
    with pytest.raises(StepstoneError, match="no task"):
        ex.next_result()


@pytest.mark.parametrize("workers", [1, 2])
def test_submit_next_result_and_a_failing_task(workers: int) -> None:
    with make_executor("local", functools.partial(ToyWorker, 1.0), workers) as ex:
        _submit_and_collect(ex)


def test_bad_executor_settings_are_refused() -> None:
    factory = functools.partial(ToyWorker, 1.0)
    with pytest.raises(ConfigError, match="executor"):
        make_executor("slurm", factory, 2)
    with pytest.raises(ConfigError, match="workers=0"):
        make_executor("local", factory, 0)
    with pytest.raises(ConfigError, match="--executor ray"):
        make_executor("local", factory, 2, address="ray://head:10001")
    with pytest.raises(ConfigError, match="does not pickle"):
        make_executor("local", lambda: ToyWorker(1.0), 2)


def test_ray_without_ray_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(ConfigError, match=r"stepstone\[cluster\]"):
        make_executor("ray", functools.partial(ToyWorker, 1.0), 2)


def test_an_interrupted_run_resumes_without_recomputing(tmp_path: Path) -> None:
    factory, calls = counting()
    store = ResultStore(tmp_path, MANIFEST, JsonCodec(), "trials")
    with InProcessExecutor(factory) as ex:
        first = []
        for out in run_resumable(TASKS, store, ex):
            first.append(out)
            if len(first) == 4:
                break  # the run stops here (a crash after the 4th result was saved)
    assert calls == [t.key for t in TASKS[:4]] and not any(o.resumed for o in first)
    assert store.keys() == [t.key for t in TASKS[:4]]
    assert sorted(p.name for p in (tmp_path / "trials").iterdir()) == [
        f"{t.key}.json" for t in TASKS[:4]
    ]  # one file per finished item, no temporary left behind

    factory, calls = counting()
    again = ResultStore(tmp_path, MANIFEST, JsonCodec(), "trials")
    with InProcessExecutor(factory) as ex:
        outs = list(run_resumable(TASKS, again, ex))
    assert calls == [t.key for t in TASKS[4:]]  # nothing already stored is recomputed
    assert [o.resumed for o in outs] == [True] * 4 + [False] * 2
    with make_executor("local", functools.partial(ToyWorker, 2.0), 1) as ex:
        fresh = {t.key: r for t, r in ex.map_unordered(TASKS)}
    assert values({o.task.key: o.result for o in outs}) == values(fresh)
    assert json.loads((tmp_path / "manifest.json").read_text()) == MANIFEST


def test_a_store_for_another_configuration_is_refused(tmp_path: Path) -> None:
    ResultStore(tmp_path, MANIFEST, JsonCodec(), "trials").save("t00", {"value": 1.0})
    other = {**MANIFEST, "nested": {"n": 500}, "extra": True}
    with pytest.raises(ManifestMismatchError) as err:
        ResultStore(tmp_path, other, JsonCodec(), "trials", what="campaign", hint="use --out")
    msg = str(err.value)
    assert isinstance(err.value, ConfigError)
    assert "campaign" in msg and "use --out" in msg
    assert "nested.n (there 1000, here 500)" in msg and "extra (there missing, here true)" in msg
    assert "scale" not in msg  # only what differs is named
    ResultStore(tmp_path, dict(MANIFEST), JsonCodec(), "trials")  # the same one opens
    (tmp_path / "manifest.json").unlink()
    with pytest.raises(StepstoneError, match=r"no manifest\.json"):
        ResultStore(tmp_path, MANIFEST, JsonCodec(), "trials")  # results of unknown origin


def test_a_corrupt_item_file_is_an_error_naming_it_and_deleting_it_recomputes(
    tmp_path: Path,
) -> None:
    store = ResultStore(tmp_path, MANIFEST, JsonCodec(), "trials")
    with InProcessExecutor(functools.partial(ToyWorker, 2.0)) as ex:
        done = {o.task.key: o.result for o in run_resumable(TASKS, store, ex)}
    bad = store.path("t03")
    bad.write_bytes(bad.read_bytes()[:10])  # truncated by something outside the store
    factory, calls = counting()
    with InProcessExecutor(factory) as ex, pytest.raises(CorruptResultError) as err:
        list(run_resumable(TASKS, store, ex))
    assert str(bad) in str(err.value) and "delete it" in str(err.value)
    bad.unlink()
    with InProcessExecutor(factory) as ex:
        again = {o.task.key: o.result for o in run_resumable(TASKS, store, ex)}
    assert calls == ["t03"] and values(again) == values(done)


def test_keys_must_be_file_names(tmp_path: Path) -> None:
    store = ResultStore(tmp_path, MANIFEST, JsonCodec())
    for key in ("../up", ".hidden", "a/b", "", "sp ace"):
        with pytest.raises(ConfigError, match="item key"):
            store.save(key, 1)
    with InProcessExecutor(functools.partial(ToyWorker, 1.0)) as ex:
        with pytest.raises(ConfigError, match="share keys"):
            list(run_resumable([TASKS[0], TASKS[0]], store, ex))
        with pytest.raises(ConfigError, match="string attribute"):
            list(run_resumable([1, 2], store, ex))  # type: ignore[misc]


KILLED_RUN = """
import functools, sys
from pathlib import Path
from stepstone.parallel import JsonCodec, ResultStore, make_executor, run_resumable
from tests.test_parallel import MANIFEST, ToyWorker, Toy
if __name__ == "__main__":
    tasks = [Toy(f"t{i:02d}", seed=100 + i, sleep_s=0.25) for i in range(6)]
    store = ResultStore(Path(sys.argv[1]), MANIFEST, JsonCodec(), "trials")
    with make_executor("local", functools.partial(ToyWorker, 2.0), 2) as ex:
        for out in run_resumable(tasks, store, ex):
            print(out.task.key, out.result["pid"], flush=True)
"""


def _alive(pid: int) -> bool:
    """Running (a zombie not yet reaped by its new parent counts as ended)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def test_a_run_killed_by_sigterm_loses_no_finished_item(tmp_path: Path) -> None:
    script = tmp_path / "run.py"
    script.write_text(KILLED_RUN)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, str(script), str(tmp_path / "c")], stdout=subprocess.PIPE, env=env
    )
    assert proc.stdout is not None
    lines = [proc.stdout.readline().decode().split() for _ in range(2)]
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGTERM
    for pid in {int(p) for _, p in lines}:  # its pool processes do not outlive it
        for _ in range(50):
            if not _alive(pid):
                break
            time.sleep(0.1)
        else:
            os.kill(pid, signal.SIGKILL)
            pytest.fail(f"pool process {pid} outlived its parent by 5 s")
    printed = [key for key, _ in lines]
    store = ResultStore(tmp_path / "c", MANIFEST, JsonCodec(), "trials")
    kept = store.keys()
    assert set(printed) <= set(kept) and len(kept) < len(TASKS)  # killed mid-way
    factory, calls = counting()
    with InProcessExecutor(factory) as ex:
        outs = {o.task.key: o.result for o in run_resumable(TASKS, store, ex)}
    assert sorted(calls) == sorted(set(t.key for t in TASKS) - set(kept))
    with InProcessExecutor(functools.partial(ToyWorker, 2.0)) as ex:
        assert values(outs) == values({t.key: r for t, r in ex.map_unordered(TASKS)})


def test_ray_actors_give_the_in_process_results() -> None:
    ray = pytest.importorskip("ray")  # the optional `cluster` extra
    factory = functools.partial(ToyWorker, 2.0)
    try:
        with make_executor("ray", factory, workers=2) as ex:
            _submit_and_collect(ex)
            on_ray = {t.key: r for t, r in ex.map_unordered(TASKS)}
    finally:
        ray.shutdown()
    with make_executor("local", factory, workers=1) as ex:
        inline = {t.key: r for t, r in ex.map_unordered(TASKS)}
    assert values(on_ray) == values(inline)


def test_closing_a_busy_pool_stops_its_workers() -> None:
    slow = [Toy(f"s{i}", seed=i, sleep_s=30.0) for i in range(2)]
    ex = make_executor("local", functools.partial(ToyWorker, 1.0), workers=2)
    with ex:
        ex.submit(TASKS[0])
        assert ex.next_result()[0] == TASKS[0]  # a worker process is up
        for t in slow:
            ex.submit(t)
        time.sleep(0.5)
        pids = [p.pid for p in ex._pool._processes.values()]  # type: ignore[attr-defined]
        assert len(pids) == 2
    t0 = time.perf_counter()
    for pid in pids:
        while _alive(pid) and time.perf_counter() - t0 < 5.0:
            time.sleep(0.05)
        assert not _alive(pid), "a busy worker outlived close()"
