"""Trials end the way they should: standing holds, gaps, falls and the goal are scored."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from stepstone.control.standing import StandingConfig, StandingController
from stepstone.errors import ConfigError
from stepstone.robot import a1
from stepstone.sim.log import LOG_FIELDS, load_log
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.scoring import ScoringConfig
from stepstone.sim.types import OutcomeKind
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TERRAIN_KINDS, TerrainConfig, make_terrain


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
@pytest.mark.parametrize("gravity_compensation", [True, False])
def test_standing_holds_for_five_seconds(kind: str, gravity_compensation: bool) -> None:
    world = World(make_terrain(TerrainConfig(kind=kind, seed=3)))
    ctrl = StandingController(StandingConfig(gravity_compensation=gravity_compensation))
    result = run_trial(world, ctrl, RunConfig(duration_s=5.0))
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome.reason
    assert result.outcome.duration_s == pytest.approx(5.0)
    log = result.log.arrays() if result.log else {}
    # Still standing at the end: height near nominal, all four feet down, level.
    assert log["base_p_world"][-1, 2] == pytest.approx(a1.NOMINAL_STANDING_HEIGHT_M, abs=0.03)
    assert log["foot_contact_sensor"][-1].all()
    assert np.abs(log["base_omega_body"][-100:]).max() < 0.05
    assert {f.surface for f in result.outcome.footsteps} <= {"start", "floor"}


def test_gravity_compensation_tracks_the_stance_better() -> None:
    errors = []
    for gc in (False, True):
        world = World(make_terrain(TerrainConfig(kind="flat", seed=0)))
        ctrl = StandingController(StandingConfig(gravity_compensation=gc))
        log = run_trial(world, ctrl, RunConfig(duration_s=2.0)).log
        assert log is not None
        q = log.arrays()["q_joints"][-1]
        errors.append(np.abs(q - a1.NOMINAL_JOINT_ANGLES_RAD).max())
    assert errors[1] < 0.5 * errors[0]


def test_foot_over_a_gap_is_scored_as_foot_in_gap() -> None:
    terrain = make_terrain(TerrainConfig(kind="aligned", seed=0, gap_min_m=0.15, gap_max_m=0.18))
    gap_start, gap_end, _ = terrain.gaps_x()[0]
    # Spawn so that the front feet hang over the middle of the first gap.
    spawn_x = 0.5 * (gap_start + gap_end) - a1.HIP_OFFSET_X_M
    world = World(terrain, WorldConfig(spawn_xy_m=(spawn_x, 0.0)))
    result = run_trial(world, StandingController(), RunConfig(duration_s=3.0))
    assert result.outcome.kind is OutcomeKind.FOOT_IN_GAP, result.outcome.reason
    assert result.outcome.reason.split()[0] in ("FR", "FL")


def test_shoved_robot_falls() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)))
    trunk = world.model.body("trunk").id

    def shove(w: World) -> None:
        if 0.5 < w.t_s < 0.8:
            w.data.xfrc_applied[trunk, 3] = 60.0  # roll moment, N m
        else:
            w.data.xfrc_applied[trunk] = 0.0

    result = run_trial(world, StandingController(), RunConfig(duration_s=4.0), on_step=shove)
    assert result.outcome.kind is OutcomeKind.FALL
    assert result.outcome.duration_s < 4.0


def test_trunk_past_the_goal_is_success() -> None:
    terrain = make_terrain(TerrainConfig(kind="aligned", seed=0))
    spawn = (terrain.goal_x + 0.5, 0.0)
    world = World(terrain, WorldConfig(spawn_xy_m=spawn))
    result = run_trial(world, StandingController(), RunConfig(duration_s=1.0))
    assert result.outcome.kind is OutcomeKind.SUCCESS
    assert result.outcome.success


def test_log_round_trip(tmp_path: Path) -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)))
    result = run_trial(world, StandingController(), RunConfig(duration_s=0.2, control_dt_s=0.004))
    assert result.log is not None and len(result.log) == 50
    loaded = load_log(result.log.save(tmp_path / "log.npz"))
    assert set(loaded) == set(LOG_FIELDS)
    assert loaded["p_feet_world"].shape == (50, 4, 3)
    np.testing.assert_allclose(np.diff(loaded["t_s"]), 0.004, atol=1e-9)


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: RunConfig(duration_s=0.0), "duration_s"),
        (lambda: RunConfig(control_dt_s=1.0), "control_dt_s"),
        (lambda: ScoringConfig(max_tilt_rad=0.0), "max_tilt_rad"),
        (lambda: StandingConfig(kp=-1.0), "kp"),
    ],
)
def test_bad_run_config_names_the_parameter(make: Callable[[], object], name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        make()


def test_control_period_must_be_a_multiple_of_the_physics_step() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)))
    with pytest.raises(ConfigError, match="multiple"):
        run_trial(world, StandingController(), RunConfig(duration_s=0.1, control_dt_s=0.0015))
