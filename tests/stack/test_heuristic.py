"""The paper's Heuristic baseline: Raibert footholds moved to the nearest steppable cell,
the convex MPC at a constant velocity, the stone stack's sensing and stop."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from stepstone.control.mpc_types import MpcConfig
from stepstone.errors import ConfigError
from stepstone.robot.single_body import RigidBodyState
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.types import OutcomeKind
from stepstone.sim.world import World
from stepstone.stack.heuristic import (
    HeuristicStoneConfig,
    HeuristicStoneController,
    raibert_foothold_xy,
)
from stepstone.stack.stones import StoneTrotConfig, StoneTrotController, with_course
from stepstone.stack.stones_config import stone_world_config
from stepstone.stack.trot_config import TrotControllerConfig
from stepstone.terrain import TerrainConfig, make_terrain


def _small_gaps(seed: int) -> TerrainConfig:
    """An aligned course with 5–8 cm gaps (crossable with the stack's 0.2 m swings)."""
    return TerrainConfig(kind="aligned", seed=seed, gap_min_m=0.05, gap_max_m=0.08)


def test_its_mpc_is_the_paper_baselines() -> None:
    """motion_imitation's convex MPC variant at its 0.025 s step (issue 12)."""
    trot = HeuristicStoneConfig().trot
    assert trot.mpc == "convex-mi" and trot.mpc_config.dt_s == 0.025
    assert trot.reference == "nominal"


def _oracles(**fields: Any) -> HeuristicStoneConfig:
    return HeuristicStoneConfig(state_source="oracle", map_source="oracle", **fields)


def _trial(tc: TerrainConfig, config: HeuristicStoneConfig, duration_s: float):
    terrain = make_terrain(tc)
    cfg = with_course(config, tc)
    assert isinstance(cfg, HeuristicStoneConfig)  # with_course keeps the subclass
    ctrl = HeuristicStoneController(cfg, terrain=terrain)
    world = World(terrain, stone_world_config(cfg))  # its oracles, camera, sensor model
    return terrain, ctrl, run_trial(world, ctrl, RunConfig(duration_s=duration_s))


def _commanded_targets_on(ctrl: HeuristicStoneController, margin_m: float, terrain) -> None:
    """Every swing target the controller commanded lies on a stone with the margin."""
    assert ctrl.target_log
    xy = np.array([(x, y) for _, _, x, y in ctrl.target_log])
    assert terrain.is_steppable(xy, margin_m=margin_m).all()


def test_the_raibert_foothold_is_motion_imitations_formula() -> None:
    # p = p_hip + v T/2 + k (v − v_cmd), by hand: 1 + 0.2·0.3 + 0.05·0.05, 2 + 0.2·0.1 + 0.05·0.1
    p = raibert_foothold_xy((1.0, 2.0), (0.3, 0.1), (0.25, 0.0), 0.4, 0.05)
    np.testing.assert_allclose(p, [1.0625, 2.025], atol=1e-12)
    tc = _small_gaps(11)
    ctrl = HeuristicStoneController(_oracles(), make_terrain(tc))
    # The CoM at (0.10, 0.02), 0.35 m/s forward and 0.05 m/s right, level; 0.25 m/s
    # commanded; schedule time 0 (a QS): FL and RR land at 0.30 s, FR and RL at 0.60 s.
    state = RigidBodyState(
        np.array([0.10, 0.02, 0.30]), np.array([0.35, -0.05, 0.0]), np.eye(3), np.zeros(3)
    )
    feet = ctrl.raibert_footholds(0.0, state)
    # FL: hip at touchdown (0.10 + 0.25·0.30 + 0.183, 0.02 + 0.047 + 0.08505), plus
    # v·0.35/2 = (0.06125, −0.00875) and 0.03·(v − v_cmd) = (0.003, −0.0015).
    np.testing.assert_allclose(feet[1], [0.42225, 0.1418], atol=1e-9)
    np.testing.assert_allclose(feet[2], [0.05625, -0.1223], atol=1e-9)  # RR: hip (−0.008, −0.11205)
    np.testing.assert_allclose(feet[0], [0.49725, -0.1223], atol=1e-9)  # FR: 0.6 s ahead


def test_bad_configurations_are_refused() -> None:
    with pytest.raises(ConfigError, match="nominal"):
        HeuristicStoneConfig(trot=TrotControllerConfig(reference="library"))
    with pytest.raises(ConfigError, match="search_radius_m"):
        HeuristicStoneConfig(search_radius_m=-0.1)
    with pytest.raises(ConfigError, match="state_source"):  # StoneTrotConfig's checks hold
        HeuristicStoneConfig(state_source="gps")
    with pytest.raises(ConfigError, match="HeuristicStoneConfig"):
        HeuristicStoneController(StoneTrotConfig())  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="library"):  # the library stack cannot run it
        StoneTrotController(HeuristicStoneConfig())
    with pytest.raises(ConfigError, match="course"):
        HeuristicStoneController(HeuristicStoneConfig(map_source="oracle"))


def test_the_full_stack_runs_on_its_own_sensors() -> None:
    """Estimator + camera + map for 1.7 s: images are fused, each step's footholds are
    chosen on the perceived map, and every commanded swing target is steppable on it
    (on this course the heuristic's trunk drifts left: at 1.8 s it finds no stone near
    its Raibert foothold and stops)."""
    tc = _small_gaps(3)
    cfg = HeuristicStoneConfig()
    assert not cfg.needs_oracle
    _, ctrl, result = _trial(tc, cfg, 1.7)
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome.reason
    assert abs(ctrl.footholds_source.frames - (1.7 * 15 + 1)) <= 1  # 15 Hz, t = 0 included
    assert len(ctrl.plans) == 6 and all(step.feasible for _, step in ctrl.plans)
    assert ctrl.last_map is not None and ctrl.target_log
    xy = np.array([(x, y) for t, _, x, y in ctrl.target_log if t > ctrl.plans[-1][0]])
    assert ctrl.last_map.is_steppable(xy).all()  # the last step's, on the last map
    est = ctrl.state_source.estimate
    assert est is not None and np.isfinite(est.covariance).all()
    assert np.isfinite(result.log.arrays()["torques"]).all()


@pytest.mark.slow
def test_with_both_oracles_on_small_gaps_it_runs_to_its_measured_outcome() -> None:
    """Aligned seed 11, gaps 5–8 cm, true state and mask, with stepstone's convex MPC
    (``trot.mpc="convex"``): the heuristic crosses (the measured outcome, recorded here),
    every commanded swing target on a stone with the margin, and its velocity reference
    constant.  (With its default, motion_imitation's MPC variant, it falls on this course
    at 2.6 s, rolled 0.8 rad: that MPC holds the two-foot contact over its horizon and
    cannot prepare the next touchdown; measured, not a test.)"""
    tc = _small_gaps(11)
    trot = dataclasses.replace(HeuristicStoneConfig().trot, mpc="convex", mpc_config=MpcConfig())
    terrain, ctrl, result = _trial(tc, _oracles(trot=trot), 20.0)
    assert result.outcome.kind is OutcomeKind.SUCCESS, result.outcome.reason
    assert "gap" not in [f.surface for f in result.outcome.footsteps]
    assert all(step.feasible for _, step in ctrl.plans)
    # (the oracle mask is per 1.25 cm cell: up to a half diagonal, 9 mm, inside the 5 cm)
    _commanded_targets_on(ctrl, 0.041, terrain)
    assert {v_ref for _, v_ref, _, _ in ctrl.velocity_log} == {0.25}


def test_no_steppable_cell_near_the_raibert_foothold_is_the_controlled_stop() -> None:
    """16–18 cm gaps and a 5 cm search radius: when a Raibert foothold falls in the gap
    (with its margins) far from any stone, the robot stops on the start platform."""
    tc = TerrainConfig(kind="aligned", seed=5, gap_min_m=0.16, gap_max_m=0.18)
    cfg = _oracles(search_radius_m=0.05, stop_hold_s=0.5)
    terrain, ctrl, result = _trial(tc, cfg, 6.0)
    assert result.outcome.kind is OutcomeKind.STOPPED, result.outcome
    assert "no steppable foothold within search_radius_m=0.05" in result.outcome.reason
    assert result.outcome.reason == ctrl.stop_reason and ctrl.holding
    assert all(f.surface == "start" for f in result.outcome.footsteps)
    assert not ctrl.plans[-1][1].feasible
    _commanded_targets_on(ctrl, 0.041, terrain)


def test_with_a_late_camera_it_waits_for_the_first_image_then_walks() -> None:
    """100 ms depth latency: the first step's decision would come before the first image
    (an empty map: a stop on the start platform); it stands until the image is in."""
    from stepstone.sim.fault_config import FaultConfig

    tc = _small_gaps(3)
    config = with_course(HeuristicStoneConfig(), tc)
    assert isinstance(config, HeuristicStoneConfig)
    terrain = make_terrain(tc)
    ctrl = HeuristicStoneController(config, terrain=terrain)
    world_config = dataclasses.replace(
        stone_world_config(config), faults=FaultConfig(depth_latency_ms=100.0)
    )
    result = run_trial(World(terrain, world_config), ctrl, RunConfig(duration_s=2.0))
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome.reason
    assert ctrl.plans and all(step.feasible for _, step in ctrl.plans)
    assert ctrl.plans[0][0] >= 0.1  # its first decision came with the first image
