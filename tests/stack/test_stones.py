"""The stone trot across the seams: map → planner → swing target → foot on the stone."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.perception.self_filter import SelfFilterConfig
from stepstone.planning.footstep_types import FootstepPlannerConfig
from stepstone.sim.fault_config import FaultConfig
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.sensor_noise_config import SensorNoiseConfig
from stepstone.sim.types import OutcomeKind, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.sensing import CameraFootholds, EstimatedState
from stepstone.stack.stones import StoneTrotConfig, StoneTrotController, with_course
from stepstone.stack.stones_config import stone_world_config
from stepstone.terrain import TerrainConfig, make_terrain
from stepstone.terrain.feasibility import course_feasibility

GAP_MIN_M, GAP_MAX_M = 0.05, 0.08  # crossable with the 0.2 m library steps


def _trial(terrain_config: TerrainConfig, config: StoneTrotConfig, duration_s: float):
    terrain = make_terrain(terrain_config)
    config = with_course(config, terrain_config)
    ctrl = StoneTrotController(config, terrain=terrain)
    world = World(terrain, stone_world_config(config))
    return terrain, ctrl, run_trial(world, ctrl, RunConfig(duration_s=duration_s))


@pytest.mark.slow
def test_with_both_oracles_it_crosses_an_aligned_course_on_the_stones() -> None:
    tc = TerrainConfig(kind="aligned", seed=11, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    assert course_feasibility(make_terrain(tc), max_swing_m=0.2).crossable
    cfg = StoneTrotConfig(state_source="oracle", map_source="oracle")
    terrain, ctrl, result = _trial(tc, cfg, 20.0)
    assert result.outcome.kind is OutcomeKind.SUCCESS, result.outcome.reason
    # Every footstep landed on a stone or a platform, never in a gap ...
    surfaces = [f.surface for f in result.outcome.footsteps]
    assert "gap" not in surfaces
    assert {f"stone_{i:03d}" for i in range(8)} <= set(surfaces)
    # ... and each planned swing target was steppable with the margin (the map → planner
    # seam) and reached within 3 cm (the planner → swing → foot seam).
    assert ctrl.plans
    for t_s, plan in ctrl.plans:
        assert plan.feasible
        targets = plan.next_targets_world
        # (the oracle mask is per 1.25 cm cell: a target may sit up to a cell's half
        # diagonal, 9 mm, closer to the edge than the 5 cm)
        assert terrain.is_steppable(targets, margin_m=0.041).all(), (t_s, targets)
        for side, leg in enumerate(plan.next_legs):
            later = [f for f in result.outcome.footsteps if f.leg == leg and f.t_s > t_s + 0.1]
            if later and later[0].t_s < t_s + 0.3:
                miss = np.hypot(*(np.array(later[0].p_world[:2]) - targets[side]))
                assert miss < 0.03, (t_s, leg, miss)


def test_foot_lines_follow_the_trunk_by_foot_line_follow() -> None:
    """Each plan's foot lines (target y minus its lateral offset) are the course's lines
    moved by foot_line_follow × the trunk's y at the planning step (the state it read),
    about the course's centre line (path_follow_footholds 0: its own test is next)."""
    from stepstone.terrain import NOMINAL_FOOT_Y_M

    tc = TerrainConfig(kind="random", seed=5, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    for follow in (0.0, 0.5):
        cfg = StoneTrotConfig(
            state_source="oracle", map_source="oracle", foot_line_follow=follow,
            path_follow_footholds=0.0,
        )  # fmt: skip
        terrain = make_terrain(tc)
        ctrl = StoneTrotController(with_course(cfg, tc), terrain=terrain)
        world = World(terrain, stone_world_config(cfg))
        result = run_trial(world, ctrl, RunConfig(duration_s=2.0, record=True))
        assert result.log is not None
        log = result.log.arrays()
        sign = np.array([-1.0, 1.0, -1.0, 1.0])  # FR, FL, RR, RL
        assert len(ctrl.plans) >= 8
        for tau_s, plan in ctrl.plans[1:]:  # (the first plans at reset: no log row)
            row = int(np.argmin(np.abs(log["t_s"] - (tau_s + ctrl._t0))))
            assert log["t_s"][row] == pytest.approx(tau_s + ctrl._t0, abs=1e-9)
            trunk_y = log["base_p_world"][row, 1]
            for k, legs in enumerate(plan.swing_legs):
                for side, leg in enumerate(legs):
                    line = plan.targets_world[k, side, 1] - plan.lateral_offsets_m[k, side]
                    want = sign[leg] * NOMINAL_FOOT_Y_M + follow * trunk_y
                    assert line == pytest.approx(want, abs=1e-9)
    with pytest.raises(ConfigError, match="foot_line_follow"):
        StoneTrotConfig(foot_line_follow=1.5)


def test_the_trunk_path_follows_the_front_footholds_by_path_follow_footholds() -> None:
    """After each feasible plan the path moves ``path_follow_footholds`` of the way to the
    middle of the front feet's next footholds; the feet's lines are the path's ± the
    nominal width (with ``foot_line_follow`` 0, as here); 0 keeps the centre line;
    ``path_max_offset_m`` keeps the path within that of the centre line."""
    from stepstone.terrain import NOMINAL_FOOT_Y_M

    tc = TerrainConfig(kind="random", seed=7, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    for follow, bound in ((0.0, None), (0.5, None), (1.0, 0.01)):
        cfg = StoneTrotConfig(
            state_source="oracle", map_source="oracle", foot_line_follow=0.0,
            path_follow_footholds=follow, path_max_offset_m=bound,
        )  # fmt: skip
        terrain = make_terrain(tc)
        ctrl = StoneTrotController(with_course(cfg, tc), terrain=terrain)
        paths: list[float] = []
        ctrl_plan_step = ctrl._plan_step

        def plan_step(*args: object, ctrl=ctrl, paths=paths, inner=ctrl_plan_step) -> None:
            paths.append(ctrl.path_y_m)  # the path each plan starts from
            inner(*args)

        ctrl._plan_step = plan_step  # type: ignore[method-assign,assignment]
        world = World(terrain, stone_world_config(cfg))
        run_trial(world, ctrl, RunConfig(duration_s=4.0, record=False))  # onto the stones
        plans = [plan for _, plan in ctrl.plans]
        assert len(plans) >= 8 and all(p.feasible for p in plans)
        sign = np.array([-1.0, 1.0, -1.0, 1.0])  # FR, FL, RR, RL
        path, bound_held = 0.0, False
        for plan, before in zip(plans, paths[-len(plans) :], strict=True):
            assert before == pytest.approx(path, abs=1e-12)
            for k, legs in enumerate(plan.swing_legs):
                for side, leg in enumerate(legs):
                    line = plan.targets_world[k, side, 1] - plan.lateral_offsets_m[k, side]
                    assert line == pytest.approx(path + sign[leg] * NOMINAL_FOOT_Y_M, abs=1e-9)
            front = plan.footholds_by_leg()[:2, 0, 1]
            path += follow * (0.5 * float(front.sum()) - path)
            if bound is not None and abs(path) > bound:
                path, bound_held = float(np.clip(path, -bound, bound)), True
        assert ctrl.path_y_m == pytest.approx(path, abs=1e-12)
        assert (path == 0.0) == (follow == 0.0)  # seed 7: its first stones sit to the left
        assert bound_held == (bound is not None)  # the 1 cm bound was met, and kept
    with pytest.raises(ConfigError, match="path_follow_footholds"):
        StoneTrotConfig(path_follow_footholds=-0.1)
    with pytest.raises(ConfigError, match="path_max_offset_m"):
        StoneTrotConfig(path_max_offset_m=-0.01)


def test_the_full_stack_runs_on_its_own_sensors() -> None:
    """Estimator + camera + map + planner for two seconds (the first standing: the gyro's
    calibration): images arrive and are fused, the planner runs on the perceived map,
    nothing reads the ground truth."""
    tc = TerrainConfig(kind="aligned", seed=3, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    _, ctrl, result = _trial(tc, StoneTrotConfig(), 2.0)
    assert not StoneTrotConfig().needs_oracle
    assert result.outcome.kind is OutcomeKind.TIMEOUT
    assert ctrl.gyro_bias_calibrated is not None  # the default stands and calibrates first
    assert ctrl.footholds_source.frames == 31  # the stack camera: 15 Hz, t = 0 included
    assert len(ctrl.plans) >= 4 and ctrl.last_map is not None
    assert ctrl.last_map.any_steppable
    est = ctrl.state_source.estimate
    assert est is not None and np.isfinite(est.covariance).all()


def test_with_a_late_camera_it_waits_for_the_first_image_then_walks() -> None:
    """100 ms depth latency (a fault): the first plan would come before the first image;
    the robot stands until the image is in the map, then trots onto the stones."""
    tc = TerrainConfig(kind="aligned", seed=3, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    config = with_course(StoneTrotConfig(), tc)
    terrain = make_terrain(tc)
    ctrl = StoneTrotController(config, terrain=terrain)
    world_config = replace(stone_world_config(config), faults=FaultConfig(depth_latency_ms=100.0))
    result = run_trial(World(terrain, world_config), ctrl, RunConfig(duration_s=4.0))
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome
    assert any(f.surface.startswith("stone") for f in result.outcome.footsteps)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("max_no_contact_s", "calibration_s", "reason", "latest_s"),
    [
        # The switches' silence: caught at the next trot step past 0.3 s, then 1 s standing.
        (0.3, 1.0, "no foot switch has read contact", 3.0 + 0.3 + 0.2 + 1.0 + 0.05),
        # Without that check the filter's velocity σ grows (IMU alone) past 0.08 m/s —
        # with the gyro's prior, not a calibrated gyro: calibrated, the filter trusts its
        # dead reckoning longer and a foot met a gap at 6.8 s, 3.8 s after the switches
        # died, before the σ crossed (session 16). The switch check (the default 0.3 s)
        # is what catches dead switches; the σ is the backstop.
        (10.0, 0.0, "the estimator's velocity σ", 8.0),
    ],
)
def test_failed_foot_switches_end_in_the_controlled_stop_not_in_a_gap(
    max_no_contact_s: float, calibration_s: float, reason: str, latest_s: float
) -> None:
    """Every foot switch dead after 2 s of trotting (a fault; the robot is walking onto
    the stones, after the calibration stand if any): the estimator loses its leg
    odometry; the robot stops on the stones and stands."""
    tc = TerrainConfig(kind="aligned", seed=3, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    stones = StoneTrotConfig(max_no_contact_s=max_no_contact_s, gyro_calibration_s=calibration_s)
    config = with_course(stones, tc)
    terrain = make_terrain(tc)
    ctrl = StoneTrotController(config, terrain=terrain)
    dead_after_s = 2.0 + calibration_s
    dead = FaultConfig(contact_dead_after_s=dead_after_s)
    world = World(terrain, replace(stone_world_config(config), faults=dead))
    result = run_trial(world, ctrl, RunConfig(duration_s=10.0))
    outcome = result.outcome
    assert outcome.kind is OutcomeKind.STOPPED, outcome
    assert reason in outcome.reason
    assert dead_after_s < outcome.duration_s < latest_s
    assert outcome.footsteps and all(f.surface != "gap" for f in outcome.footsteps)
    assert any(f.surface.startswith("stone") for f in outcome.footsteps)  # it had walked on


def test_a_late_image_is_fused_at_the_pose_it_was_captured_at() -> None:
    """The estimator's recent poses are kept: ``pose(t)`` is the estimate of the last
    update at or before t (an image's capture time), so a late image reaches the map
    where it was taken, not where the robot is when it arrives."""
    terrain = make_terrain(TerrainConfig(kind="flat", seed=0))
    world = World(terrain, WorldConfig(sensor_noise=SensorNoiseConfig.a1(seed=1)))
    state = EstimatedState()

    def p_at(t_s: float | None = None) -> np.ndarray:
        pose = state.pose(t_s)
        assert pose is not None
        return pose.p_world.copy()

    readings = world.reset()
    state.reset(readings)
    kept = [(readings.t_s, p_at())]
    rng = np.random.default_rng(0)
    for _ in range(200):  # the trunk sags and shakes under random torques: poses differ
        readings = world.step(rng.normal(0.0, 3.0, 12), n_substeps=2)
        state.update(readings)
        kept.append((readings.t_s, p_at()))
    world.close()
    for t, p in kept[-150::7]:
        np.testing.assert_array_equal(p_at(t), p)
        np.testing.assert_array_equal(p_at(t + 0.0005), p)  # between updates
    assert np.linalg.norm(kept[-1][1] - kept[-150][1]) > 1e-3
    np.testing.assert_array_equal(p_at(), kept[-1][1])  # no time: the latest
    oldest = state.pose(-1.0)
    assert oldest is not None  # older than the history: its oldest pose


def test_the_robot_carries_its_sensor_model_seeded_by_the_course() -> None:
    """Noisy A1-class sensors by default; each course its own noise (camera too); the
    world the run builds has them; None gives perfect sensors."""
    cfg = StoneTrotConfig()
    assert cfg.sensor_noise == SensorNoiseConfig.a1()
    a, b = (TerrainConfig(kind="random", seed=s) for s in (7, 8))
    ca, cb = with_course(cfg, a), with_course(cfg, b)
    assert ca.sensor_noise is not None and ca.sensor_noise.seed == 7 and ca.camera.seed == 7
    assert cb.sensor_noise is not None and cb.sensor_noise.seed == 8
    world = stone_world_config(ca)
    assert world.sensor_noise == ca.sensor_noise and world.camera == ca.camera
    assert not world.oracle
    assert stone_world_config(StoneTrotConfig(sensor_noise=None)).sensor_noise is None
    oracle = stone_world_config(StoneTrotConfig(state_source="oracle", map_source="oracle"))
    assert oracle.oracle and oracle.camera is None
    # A world that sets its own sensors keeps them.
    mine = WorldConfig(sensor_noise=SensorNoiseConfig.noise_free())
    assert stone_world_config(ca, mine).sensor_noise == SensorNoiseConfig.noise_free()


def test_the_support_pull_acts_only_while_the_swinging_pair_marks_time() -> None:
    """Over a short walk with the pull on, the reference's feet anchor is set exactly at
    the steps whose swinging pair steps at most edge_progress_m (and the gain reaches the
    reference); a bad gain is refused."""
    tc = TerrainConfig(kind="aligned", seed=11, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    cfg = StoneTrotConfig(state_source="oracle", map_source="oracle", support_gain_per_s=1.0)
    terrain = make_terrain(tc)
    ctrl = StoneTrotController(with_course(cfg, tc), terrain=terrain)
    assert ctrl.stepped.support_gain_per_s == 1.0
    anchored: list[bool] = []
    select = ctrl.stepped.select

    def spy(*args: object, **kwargs: object) -> object:
        anchored.append(kwargs.get("feet_x_m") is not None)
        return select(*args, **kwargs)  # type: ignore[arg-type]

    ctrl.stepped.select = spy  # type: ignore[method-assign, assignment]
    world = World(terrain, stone_world_config(cfg))
    run_trial(world, ctrl, RunConfig(duration_s=3.0))
    still = [
        float(np.abs(plan.l0).max()) <= cfg.planner.edge_progress_m
        for _, plan in ctrl.plans
        if plan.feasible
    ]
    assert anchored == still and any(still) and not all(still)
    with pytest.raises(ConfigError, match="support_gain_per_s"):
        StoneTrotConfig(support_gain_per_s=-1.0)


def test_bad_configurations_are_refused() -> None:
    with pytest.raises(ConfigError, match="state_source"):
        StoneTrotConfig(state_source="gps")
    with pytest.raises(ConfigError, match="library"):
        from stepstone.stack.trot_config import TrotControllerConfig

        StoneTrotConfig(trot=TrotControllerConfig(reference="nominal"))
    with pytest.raises(ConfigError, match="course"):
        StoneTrotController(StoneTrotConfig(map_source="oracle"))


@pytest.mark.slow
def test_a_plan_that_would_stop_is_searched_again_and_the_robot_walks_on() -> None:
    """Aligned course 7433, both oracles: at 6.4 s RL stands 1–3 cm behind its stone's
    steppable end and the lag bound sends it across from there, a centimetre beyond its
    largest step: without the second search the robot stops; with it (the default) that
    plan's stopped foot is replanned, steps to the edge, and the robot walks on past the
    place where it stopped (the map → planner → controller seam)."""
    tc = TerrainConfig(kind="aligned", seed=7433)
    cfg = StoneTrotConfig(state_source="oracle", map_source="oracle", stop_hold_s=0.5)
    off = replace(cfg, planner=replace(cfg.planner, blocked_lag_m=None, blocked_lead_m=None))
    _, _, result = _trial(tc, off, 8.0)
    assert result.outcome.kind is OutcomeKind.STOPPED, result.outcome
    assert "the lag bound, max_lag_m=0.2 m" in result.outcome.reason
    x_stop = result.outcome.distance_m
    _, ctrl, result = _trial(tc, cfg, 8.0)
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome  # walking at 8 s
    replanned = [plan for _, plan in ctrl.plans if plan.foot_replanned.any()]
    assert replanned and all(plan.feasible for plan in replanned)
    assert result.outcome.distance_m > x_stop + 0.3
    assert "gap" not in {f.surface for f in result.outcome.footsteps}


def test_a_gap_wider_than_the_largest_step_ends_stopped_not_in_the_gap() -> None:
    """Gaps of 21-24 cm need swings of 0.31-0.34 m with the 5 cm margin; the shipped
    library's longest is 0.3 m: the robot stops on the start platform and stands."""
    tc = TerrainConfig(kind="aligned", seed=5, gap_min_m=0.21, gap_max_m=0.24)
    assert not course_feasibility(make_terrain(tc), max_swing_m=0.3).crossable
    cfg = StoneTrotConfig(state_source="oracle", map_source="oracle", stop_hold_s=0.5)
    _, ctrl, result = _trial(tc, cfg, 6.0)
    assert result.outcome.kind is OutcomeKind.STOPPED, result.outcome
    assert "gap wider than the largest step" in result.outcome.reason
    assert result.outcome.reason == ctrl.stop_reason
    assert all(f.surface == "start" for f in result.outcome.footsteps)
    # It stood: after the stop decision no foot left the ground.
    assert ctrl.stepped.holding


class _CameraCut:
    """The controller, its depth images cut off from ``cut_s`` on (a camera that dies)."""

    def __init__(self, ctrl: StoneTrotController, cut_s: float) -> None:
        self.ctrl, self.cut_s = ctrl, cut_s

    def reset(self, readings: SensorReadings) -> None:
        self.ctrl.reset(readings)

    def step(self, t_s: float, readings: SensorReadings) -> np.ndarray:
        if readings.t_s >= self.cut_s:
            readings = replace(readings, depth=None)
        return self.ctrl.step(t_s, readings)

    @property
    def stop_reason(self) -> str | None:
        return self.ctrl.stop_reason


def test_a_lost_camera_stream_ends_in_the_controlled_stop() -> None:
    """The depth stream dies at 0.63 s: past ``max_image_age_s`` (0.5 s) without an image
    the robot stops rather than step on a map that no longer moves with it."""
    tc = TerrainConfig(kind="aligned", seed=3, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    config = with_course(StoneTrotConfig(stop_hold_s=0.3), tc)
    terrain = make_terrain(tc)
    ctrl = StoneTrotController(config, terrain=terrain)
    world = World(terrain, stone_world_config(config))
    result = run_trial(world, _CameraCut(ctrl, 0.63), RunConfig(duration_s=3.0))
    assert result.outcome.kind is OutcomeKind.STOPPED, result.outcome
    assert "camera stream is lost" in result.outcome.reason
    assert 9 <= ctrl.footholds_source.frames <= 11  # 15 Hz until the cut
    stop_t = ctrl._hold_since_s  # the first step planned past 0.5 s without an image
    assert stop_t is not None and 1.0 <= stop_t <= 1.13 + ctrl.stepped.step_period_s


def test_a_camera_that_never_delivers_stops_at_the_start() -> None:
    """Every depth frame lost (the fault): the robot stands waiting for the first image,
    then, past ``max_image_age_s``, stops before its first step."""
    tc = TerrainConfig(kind="aligned", seed=3, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    config = with_course(StoneTrotConfig(stop_hold_s=0.3), tc)
    terrain = make_terrain(tc)
    ctrl = StoneTrotController(config, terrain=terrain)
    faults = FaultConfig(depth_frame_loss_fraction=1.0)
    world = World(terrain, replace(stone_world_config(config), faults=faults))
    result = run_trial(world, ctrl, RunConfig(duration_s=3.0))
    assert result.outcome.kind is OutcomeKind.STOPPED, result.outcome
    assert "camera stream is lost" in result.outcome.reason
    assert ctrl.footholds_source.frames == 0
    assert all(f.surface == "start" for f in result.outcome.footsteps)


@pytest.mark.slow
def test_the_full_stack_crosses_an_aligned_course_on_its_own_sensors() -> None:
    """Estimator, camera, elevation map, planner, library gaits, GVMPC — no ground truth
    reaches the controller — across a seeded aligned course with narrow gaps."""
    tc = TerrainConfig(kind="aligned", seed=100, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    _, ctrl, result = _trial(tc, StoneTrotConfig(), 20.0)
    assert result.outcome.kind is OutcomeKind.SUCCESS, result.outcome.reason
    assert "gap" not in [f.surface for f in result.outcome.footsteps]
    assert ctrl.footholds_source.frames > 150  # the camera map, 15 Hz


def _stone_top_heights(ctrl: StoneTrotController, terrain) -> np.ndarray:
    """Mapped heights of the cells well inside the stones' tops (true height 0), m."""
    source = ctrl.footholds_source
    assert isinstance(source, CameraFootholds)
    snap = source.pipeline.map.snapshot()
    xy = snap.geometry.centers_xy()[snap.known]
    inside = terrain.is_steppable(xy, margin_m=0.02) & (xy[:, 0] > 0.3)
    return snap.height[snap.known][inside]


@pytest.mark.slow
def test_the_legs_the_camera_sees_do_not_reach_the_map() -> None:
    """The camera sees the front legs; fused, their points stand as 5–15 cm obstacles on
    the stones (the map keeps the upper envelope) and wipe out the footholds the hind legs
    need. The self-filter keeps every stone top flat; without it, the legs are there."""
    tc = TerrainConfig(kind="aligned", seed=4)
    tops = {}
    # The walk this was measured on (fixed foot lines, no lead bound): there, without the
    # filter, a front leg stands in the camera's view over stones the hind legs need.
    fixed = replace(StoneTrotConfig(), foot_line_follow=0.0, planner=FootstepPlannerConfig())
    for enabled in (True, False):
        cfg = replace(fixed, self_filter=SelfFilterConfig(enabled=enabled))
        terrain, ctrl, _ = _trial(tc, cfg, 4.0)
        tops[enabled] = _stone_top_heights(ctrl, terrain)
        assert tops[enabled].size > 1000
    assert tops[True].max() < 0.02  # (far edges may read low: range noise, not legs)
    assert tops[False].max() > 0.05


@pytest.mark.slow
def test_the_full_stack_crosses_the_paper_s_gaps() -> None:
    """The default course (gaps 7–18 cm, the paper's), full stack, default noise: the hind
    feet step on stones remembered from the camera, and a crossing that needs a short
    step first (to reach the next stone within the 0.3 m swing) is taken, not put off."""
    tc = TerrainConfig(kind="aligned", seed=7)
    assert course_feasibility(make_terrain(tc)).crossable
    _, _, result = _trial(tc, StoneTrotConfig(), 25.0)
    assert result.outcome.kind is OutcomeKind.SUCCESS, result.outcome.reason
    assert "gap" not in [f.surface for f in result.outcome.footsteps]


def test_a_standstill_calibration_removes_a_constant_gyro_bias() -> None:
    """An uncalibrated gyro (0.01 rad/s on every axis, a fault): with
    ``gyro_calibration_s`` the robot stands first, takes the bias from the readings less
    the rate its fixed feet show, and restarts its filter with it at the pose the feet
    give; without it, the heading drifts at the bias."""
    from stepstone.geometry import yaw_of

    tc = TerrainConfig(kind="aligned", seed=3, gap_min_m=GAP_MIN_M, gap_max_m=GAP_MAX_M)
    terrain = make_terrain(tc)
    yaw_error = {}
    for seconds in (0.0, 1.0):
        config = with_course(StoneTrotConfig(gyro_calibration_s=seconds), tc)
        ctrl = StoneTrotController(config, terrain=terrain)
        faults = FaultConfig(gyro_bias_rps=0.01)
        world = World(terrain, replace(stone_world_config(config), faults=faults))
        run_trial(world, ctrl, RunConfig(duration_s=3.0, record=False))
        assert ctrl.base is not None
        yaw_error[seconds] = yaw_of(ctrl.base.R_world_body) - yaw_of(
            world.base_state().R_world_body
        )
        if seconds:
            assert ctrl.gyro_bias_calibrated is not None
            np.testing.assert_allclose(ctrl.gyro_bias_calibrated, 0.01, atol=1e-3)
            first_step = min(tau for tau, plan in ctrl.plans)
            assert first_step >= seconds  # it stood out the calibration before planning
        else:
            assert ctrl.gyro_bias_calibrated is None
    assert abs(yaw_error[1.0]) < 3e-3 < 0.02 < abs(yaw_error[0.0])  # 0.01 rad/s for 3 s


def test_a_pushed_trunk_replans_or_marks_time_rather_than_stop() -> None:
    """A 5 N s push at 1-3 s (random course 8004, a fault-matrix case) leaves the trunk
    8 cm to the side on the start platform; the foot lines follow it and miss the first
    right stone (> 12 cm away): the plan stops. With ``recentre_when_blocked`` the plan
    that would stop is made again on the course's own lines, and with
    ``blocked_mark_time_steps`` the feet mark time where they stand while the trunk
    steers back between them: either way the robot steps on, never into a gap. All with
    the trunk's path on the course's centre line (``path_follow_footholds`` 0, the
    default until session 15); with the path following its footholds (the default) the
    trunk is not held 8 cm aside and walks on too. Every variant with the sensing the
    fault matrix traced it with (no calibration stand, raw switches: the defaults until
    session 16), so the push meets the trot where it did."""
    from stepstone.sim.faults import parse_fault

    tc = TerrainConfig(kind="random", seed=8004)
    terrain = make_terrain(tc)
    outcomes = {}
    traced = {"gyro_calibration_s": 0.0, "contact_debounce_samples": 1}
    centre = {**traced, "path_follow_footholds": 0.0}
    variants = {
        "stop": centre,
        "recentre": {**centre, "recentre_when_blocked": True},
        "mark time": {**centre, "blocked_mark_time_steps": 4},
        "follow footholds": traced,
    }
    for name, options in variants.items():
        config = with_course(StoneTrotConfig(**options), tc)  # type: ignore[arg-type]
        ctrl = StoneTrotController(config, terrain=terrain)
        faults = parse_fault(["push=5"], seed=8004)
        world = World(terrain, replace(stone_world_config(config), faults=faults))
        outcomes[name] = run_trial(world, ctrl, RunConfig(duration_s=6.0, record=False)).outcome
    assert outcomes["stop"].kind is OutcomeKind.STOPPED, outcomes["stop"]
    assert "no steppable foothold" in outcomes["stop"].reason
    for name in ("recentre", "mark time", "follow footholds"):
        on = outcomes[name]
        assert on.kind is OutcomeKind.TIMEOUT, (name, on)  # still walking at 6 s
        assert all(f.surface != "gap" for f in on.footsteps)
        rows = {f.surface[:9] for f in on.footsteps}  # stone_000_R -> stone_000: the row
        assert {"stone_000", "stone_001"} <= rows, name
    with pytest.raises(ConfigError, match="blocked_mark_time_steps"):
        StoneTrotConfig(blocked_mark_time_steps=21)


@pytest.mark.slow
def test_under_imu_noise_the_trunk_follows_the_stones_not_the_drifting_frame() -> None:
    """IMU noise ×3 on random course 8042 (a fault-matrix case, traced): the heading
    drifts ≈ 37 mrad and the trunk, held on the course's centre line in the estimator's
    frame, walks 5 cm off the stones' real line; at 15.8 s a left stone lies beyond its
    foot's lateral band and the robot stops. With ``path_follow_footholds`` the trunk
    follows its front footholds and walks on over that row, never into a gap. Both with
    the sensing it was traced with (no calibration stand, raw switches: the defaults
    until session 16)."""
    from stepstone.sim.faults import parse_fault

    tc = TerrainConfig(kind="random", seed=8042)
    terrain = make_terrain(tc)
    outcomes = {}
    for follow in (0.0, 1.0):
        stones = StoneTrotConfig(
            path_follow_footholds=follow, gyro_calibration_s=0.0, contact_debounce_samples=1
        )
        config = with_course(stones, tc)
        ctrl = StoneTrotController(config, terrain=terrain)
        faults = parse_fault(["imu_noise=3"], seed=8042)
        world = World(terrain, replace(stone_world_config(config), faults=faults))
        outcomes[follow] = run_trial(world, ctrl, RunConfig(duration_s=17.0, record=False)).outcome
    assert outcomes[0.0].kind is OutcomeKind.STOPPED, outcomes[0.0]
    assert "no steppable foothold" in outcomes[0.0].reason
    on = outcomes[1.0]
    assert on.kind is OutcomeKind.TIMEOUT, on  # still walking at 17 s
    assert all(f.surface != "gap" for f in on.footsteps)
    assert on.distance_m > outcomes[0.0].distance_m + 0.2
