"""Write the gait-library file of a finished build (the format: :mod:`stepstone.library.store`)."""

from __future__ import annotations

import json
import os
import platform
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import StepstoneError
from stepstone.library.store import FORMAT_VERSION, checksum
from stepstone.robot.model_hash import model_hash
from stepstone.trajopt.build import BuildReport
from stepstone.trajopt.nlp import TrotNlp


def write_library(path: Path, report: BuildReport, nlp: TrotNlp, extra: dict[str, Any]) -> None:
    """Write the library of a finished build (every grid point must have a record)."""
    grid, keys = report.grid, report.grid.keys()
    missing = [grid.name(k) for k in keys if k not in report.records]
    if missing:
        raise StepstoneError(f"cannot write a library with {len(missing)} gaits missing")
    if nlp.config != report.config:
        raise StepstoneError("the NLP given to write_library is not the one the build used")
    recs = [report.records[k] for k in keys]
    gaits, nodes = [], []
    for rec in recs:
        gaits.append(nlp.gait_from_x(rec.solution.x, rec.solution.steps))
        phases, _ = nlp.trajectory(rec.solution.x)
        nodes.append(phases)
    cat = lambda f: np.stack([np.concatenate([f(ph) for ph in p]) for p in nodes])  # noqa: E731
    arrays: dict[str, NDArray[Any]] = {
        "format_version": np.array(FORMAT_VERSION),
        "model_hash": np.array(model_hash()),
        "grid_m": grid.values,
        "nlp_config": np.array(json.dumps(asdict(report.config))),
        "build": np.array(
            json.dumps(
                {
                    "workers": report.workers,
                    "wall_time_s_last_run": report.wall_time_s,
                    "runs": report.runs,
                    "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
                    "report": report.summary(),
                    **extra,
                }
            )
        ),
        "converged": np.array([r.converged for r in recs]),
        "status": np.array([r.solution.status for r in recs]),
        "source": np.array([r.source for r in recs]),
        "iterations": np.array([r.iterations for r in recs], dtype=np.int64),
        "starts": np.array([len(r.attempts) for r in recs], dtype=np.int64),
        "wall_time_s": np.array([r.wall_time_s for r in recs]),
        "cpu_time_s": np.array([r.cpu_time_s for r in recs]),
        "objective": np.array([r.solution.objective for r in recs]),
        "max_violation": np.array([r.solution.max_violation for r in recs]),
        "steps": np.stack([g.steps for g in gaits]),
        "durations_s": np.stack([g.durations_s for g in gaits]),
        "coeffs": np.stack([g.coeffs for g in gaits]),
        "footholds_m": np.stack([g.footholds_m for g in gaits]),
        "ds_stance": np.array(gaits[0].ds_stance, dtype=np.int64),
        "nodes_per_phase": np.array([len(ph.t_s) for ph in nodes[0]], dtype=np.int64),
        "node_t_s": cat(lambda ph: ph.t_s),
        "node_q": cat(lambda ph: ph.q).astype(np.float32),
        "node_dq": cat(lambda ph: ph.dq).astype(np.float32),
        "node_tau": cat(lambda ph: ph.tau).astype(np.float32),
    }
    arrays["checksum"] = np.array(checksum(arrays))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)
