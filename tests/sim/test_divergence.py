"""A diverged simulation ends the trial as ``sim_diverged`` (issue 14 part 2, item 2).

MuJoCo answers a huge or non-finite acceleration by resetting the state and the clock to
zero and counting a warning; before this was detected, a 1e12 N push at 0.5 s was scored
as "foot_in_gap at 0.002 s" (the reset state) and MuJoCo wrote MUJOCO_LOG.TXT into the
current folder.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from stepstone.control.standing import StandingController
from stepstone.errors import SimulationDivergedError, SimulationError
from stepstone.robot import a1
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.types import OutcomeKind
from stepstone.sim.world import World
from stepstone.terrain import TerrainConfig, make_terrain


def _push_at(t_push_s: float, force_n: float) -> Callable[[World], None]:
    def push(world: World) -> None:
        if world.t_s >= t_push_s:
            world.data.xfrc_applied[world.model.body("trunk").id, 0] = force_n

    return push


def test_a_huge_push_ends_the_trial_as_sim_diverged_at_its_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    world = World(make_terrain(TerrainConfig(kind="aligned")))
    result = run_trial(
        world, StandingController(), RunConfig(duration_s=1.0), on_step=_push_at(0.5, 1e12)
    )
    o = result.outcome
    assert o.kind is OutcomeKind.SIM_DIVERGED, (o.kind, o.reason)
    assert "diverged" in o.reason and "acceleration" in o.reason
    assert o.duration_s == pytest.approx(0.5, abs=0.01)  # not the reset clock's 0.002 s
    assert abs(o.distance_m) < 0.05  # the last good step's, not the reset pose's
    assert result.log is not None and len(result.log) == pytest.approx(250, abs=2)
    assert o.to_dict()["kind"] == "sim_diverged"
    # MuJoCo's warning went to Python's logging, not to a file in the current folder.
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_world_step_raises_divergence_with_the_time_before_the_reset() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat")))
    for _ in range(10):
        world.step(np.zeros(a1.N_JOINTS), n_substeps=2)
    world.data.xfrc_applied[world.model.body("trunk").id, 2] = -1e13
    with pytest.raises(SimulationDivergedError) as info:
        world.step(np.zeros(a1.N_JOINTS), n_substeps=2)
    assert isinstance(info.value, SimulationError)
    assert info.value.t_s == pytest.approx(0.02)
    # World.reset clears MuJoCo's warnings: the world is usable again.
    world.data.xfrc_applied[:] = 0.0
    world.reset()
    world.step(np.zeros(a1.N_JOINTS), n_substeps=2)


def test_a_moderate_push_is_still_scored_normally() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat")))
    result = run_trial(
        world, StandingController(), RunConfig(duration_s=1.0), on_step=_push_at(0.3, 2e3)
    )
    assert result.outcome.kind is OutcomeKind.FALL
