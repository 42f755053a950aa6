"""One campaign trial → one JSON-able record, and the worker that runs them.

A record (:func:`run_campaign_trial`) holds: ``terrain``, ``controller``, ``seed``,
``index`` (trial i of its cell), ``outcome`` (an :class:`~stepstone.sim.types.OutcomeKind`
value) and ``reason``, ``duration_s`` (simulated), ``distance_m`` (trunk's forward
travel), ``mean_speed_mps`` (distance / duration), ``stones_stepped`` and ``footsteps``,
the course-feasibility oracle's ``crossable``, ``required_swing_m`` (None if no path
exists), ``margin_m`` and ``max_swing_m`` (with the controller's own margin and largest
swing), the course's ``largest_gap_m``, ``mpc_fallbacks`` (failed QP solves replaced by
the MPC's fallback forces; None for a controller without an MPC) and ``wall_s``.

A trial that raises returns ``{"error": …}`` instead (with its cell and seed): the
runner reports it and does not store it, so the next run tries it again.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import replace
from typing import Any

from stepstone.experiments.campaign_spec import CampaignSpec, CampaignTrial, campaign_world
from stepstone.sim.loop import run_trial
from stepstone.sim.world import World
from stepstone.stack.registry import controller_entry
from stepstone.terrain import make_terrain
from stepstone.terrain.feasibility import course_feasibility


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run_campaign_trial(spec: CampaignSpec, trial: CampaignTrial) -> dict[str, Any]:
    """Run ``trial`` of ``spec`` (a fresh world and controller) and return its record."""
    t0 = time.perf_counter()
    setup = spec.setup(trial.controller)
    entry = controller_entry(setup.name)
    terrain_config = spec.settings.terrain_config(trial.terrain, trial.seed)
    terrain = make_terrain(terrain_config)
    config, world_config = setup.config, setup.world
    if entry.takes_course:  # the stone trots: the start prior and the noise seeds of this course
        from stepstone.stack.stones_config import with_course

        config = with_course(config, terrain_config)
        # The world carries the robot's sensors as this course seeds them (sensor model and
        # camera), as `stepstone run` builds it: the same course gives the same trial.
        world_config = campaign_world(entry, config, spec.settings.oracle)
    faults = spec.settings.fault_config(trial.seed)
    if faults is not None:
        world_config = replace(world_config, faults=faults)
    world = World(terrain, world_config)
    terrain = world.terrain  # the course as built (a stone-height fault moves stones)
    try:
        controller = entry.make(config, terrain)
        outcome = run_trial(world, controller, spec.run).outcome
    finally:
        world.close()
    feasible = course_feasibility(terrain, margin_m=setup.margin_m, max_swing_m=setup.max_swing_m)
    mpc = getattr(controller, "mpc", None)
    fallbacks = getattr(mpc, "fallback_count", None)
    stones = {f.surface for f in outcome.footsteps if f.surface.startswith("stone")}
    return {
        "terrain": trial.terrain,
        "controller": trial.controller,
        "seed": trial.seed,
        "index": trial.index,
        "outcome": outcome.kind.value,
        "reason": outcome.reason,
        "duration_s": outcome.duration_s,
        "distance_m": outcome.distance_m,
        "mean_speed_mps": outcome.distance_m / outcome.duration_s if outcome.duration_s else 0.0,
        "stones_stepped": len(stones),
        "footsteps": len(outcome.footsteps),
        "crossable": feasible.crossable,
        "required_swing_m": _finite(feasible.required_swing_m),
        "margin_m": feasible.margin_m,
        "max_swing_m": feasible.max_swing_m,
        "largest_gap_m": feasible.largest_gap_m,
        "mpc_fallbacks": None if fallbacks is None else int(fallbacks),
        "wall_s": time.perf_counter() - t0,
    }


class TrialWorker:
    """A worker for :mod:`stepstone.parallel`: campaign trial → record (or an error
    record if the trial raised; module docstring)."""

    def __init__(self, spec: CampaignSpec) -> None:
        self.spec = spec

    def __call__(self, trial: CampaignTrial) -> dict[str, Any]:
        try:
            return run_campaign_trial(self.spec, trial)
        except Exception as exc:
            return {
                "terrain": trial.terrain,
                "controller": trial.controller,
                "seed": trial.seed,
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=8),
            }


# Wall seconds per simulated second on this project's 2-core machine, two workers
# (runs/check_g3000, 2026-12-24): the full stack ≈ 1.1, with both oracles ≈ 0.3
# (the state or map oracle alone, not measured: between); the flat trots ≈ 0.15.
# Rough: a first guess until a campaign's own trials say better.
_WALL_PER_SIM = {"none": 1.1, "state": 0.8, "map": 0.6, "both": 0.3}
_WALL_PER_SIM_FLAT = 0.15
_SETUP_WALL_S = 1.5


def estimate_wall_s(
    spec: CampaignSpec,
    trials: list[CampaignTrial],
    workers: int,
    measured: list[dict[str, Any]] | None = None,
) -> float:
    """Rough wall time of ``trials`` on ``workers`` workers, s: each trial simulated to
    the goal at the commanded speed (or the time limit), times the wall per simulated
    second of this campaign's finished trials (``measured``) or of earlier measurements."""
    if not trials:
        return 0.0
    s = spec.settings
    goal_x_m = {}
    for kind in s.terrains:
        goals = [make_terrain(s.terrain_config(kind, s.seed + i)).goal_x for i in range(3)]
        goal_x_m[kind] = sum(goals) / len(goals)
    done = [r for r in measured or [] if r.get("duration_s")]
    total = 0.0
    for t in trials:
        setup = spec.setup(t.controller)
        cell = [r for r in done if r["controller"] == t.controller and r["terrain"] == t.terrain]
        if cell:
            total += sum(r["wall_s"] for r in cell) / len(cell)
            continue
        command = getattr(getattr(setup.config, "trot", setup.config), "command", None)
        vx = max(getattr(command, "vx_mps", 0.25), 0.05)
        sim_s = min(s.duration_s, (goal_x_m[t.terrain] + 0.3) / vx + 1.0)
        takes_course = controller_entry(setup.name).takes_course
        factor = _WALL_PER_SIM[s.oracle] if takes_course else _WALL_PER_SIM_FLAT
        total += _SETUP_WALL_S + sim_s * factor
    return total / max(1, min(workers, len(trials)))


def format_duration(seconds: float) -> str:
    """``45 s``, ``3.2 min``, ``1.5 h``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def without_wall(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` less its wall time: what every executor gives bit for bit."""
    return {k: v for k, v in record.items() if k != "wall_s"}
