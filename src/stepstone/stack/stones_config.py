"""The stone trot's configuration (light: no controller code is imported with it).

:class:`StoneTrotConfig` is everything :class:`stepstone.stack.stones.StoneTrotController`
takes; :func:`with_course` sets its start-platform prior from a course.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from stepstone.errors import ConfigError, check_choice, check_fields, check_range
from stepstone.estimation.base_estimator import BaseEstimatorConfig
from stepstone.perception.segmentation import SegmentationConfig
from stepstone.perception.self_filter import SelfFilterConfig
from stepstone.planning.footstep_types import FootstepPlannerConfig
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.depth_config import DepthCameraConfig
from stepstone.sim.sensor_noise_config import SensorNoiseConfig
from stepstone.sim.world import WorldConfig
from stepstone.stack.trot_config import TrotControllerConfig

STATE_SOURCES = ("estimator", "oracle")
MAP_SOURCES = ("camera", "oracle")


def _stone_estimator() -> BaseEstimatorConfig:
    """The filter starts from the level start platform's pose (the feet plane,
    :func:`stepstone.stack.sensing.level_start_state`): its attitude prior is that
    pose's accuracy (≈ 3 mrad: millimetres over the 0.37 m between the feet), tight
    enough that the accelerometer's bias is read as bias, not as tilt."""
    base = BaseEstimatorConfig()
    return replace(base, inekf=replace(base.inekf, initial_rotation_std_rad=0.003))


def _stone_planner() -> FootstepPlannerConfig:
    """The planner with the stone trot's band, lead bound and second search (see
    ``planner`` below)."""
    return FootstepPlannerConfig(
        lateral_limit_m=0.12, max_lead_m=0.15, blocked_lead_m=0.3, blocked_lag_m=0.4
    )


@dataclass(frozen=True)
class StoneTrotConfig:
    """Everything :class:`StoneTrotController` takes.

    trot: the trot underneath (MPC kind and settings, swing, command — default 0.25 m/s
        forward, the paper's; its ``reference`` must be "library": the schedule is the
        library gait's at the commanded speed).
    planner: the footstep planner (``step_range_m`` must lie inside the library's grid).
        Four fields differ from the planner's own defaults, for the trunk-following foot
        lines (``foot_line_follow``): ``lateral_limit_m`` 12 cm (the lines move with the
        trunk, so the band also spans its sideways offset from the course's centre line;
        at 9 cm hind feet stopped before stones off their lines, 3 of 12 hard seeds), and
        ``max_lead_m`` 15 cm: no foot lands more than that ahead of its nominal
        progression. Without the bound a hind foot crossed a gap early and landed
        0.17–0.3 m ahead of its nominal (out of the leg's reach, under the belly), the
        feet bunched 0.25–0.30 m apart front to hind instead of 0.37, and the trot fell
        sideways off its diagonals or swung a hind foot short into the next gap
        (full-stack random seeds 7090, 7103). The bound deadlocks at a gap's edge
        (``FootstepPlannerConfig.edge_lead_m``: all four feet marked time at their
        stones' edges for 30 s on aligned 7307, both oracles); the planner's edge relief
        for it is off here: with it (25 cm) the both-oracle campaign on seeds 7400–7499
        went worse (see ``support_gain_per_s``). A plan that would stop is searched
        again with the bounds relaxed (``blocked_lead_m`` 0.3, ``blocked_lag_m`` 0.4 m:
        the largest step, twice the lag bound): of the 7 both-oracle stops on seeds
        7400–7499 (a foot the lag bound made progress 1–3 cm on its first swing, with no
        steppable foothold between there and its largest step), 6 then crossed and 1
        stepped into a gap. Only trials that stopped change.
    state_source: "estimator" (the InEKF on the sensors) or "oracle" (ground truth).
    map_source: "camera" (depth images → elevation map) or "oracle" (true mask).
    estimator: the InEKF's settings. camera: the depth camera the robot carries (the run
        mounts this one on the world); default the D435 model at 212 × 120 and 15 Hz, a
        quarter of the pixels and half the rate of the perception default (424 × 240,
        30 Hz), for speed: rendering is the stack's largest cost.
    sensor_noise: the errors of the robot's IMU, encoders and contact switches (the run
        puts this model in the world); default the A1-class model
        (:meth:`SensorNoiseConfig.a1`); None for perfect sensors. :func:`with_course`
        seeds it (and the camera's noise) from the course seed, so trials differ.
    segmentation: the map's steppable segmentation. Its drop test (a cell whose points
        fall below its level holds a slot) is off here: on the estimated pose it reads
        the trunk height's residual error (millimetres, varying from frame to frame) as
        drops and erases whole stones ahead (measured: with it the full stack stopped at
        0.4–1.7 m on aligned seeds 0 and 1 for want of a mask; without it both crossed).
    self_filter: the points of the robot's own legs in its depth images, dropped before
        they reach the map (:mod:`stepstone.perception.self_filter`; ``enabled=False``
        fuses them, as stepstone did before: the legs' points poison the stones' cells).
    support_gain_per_s: while the swinging pair marks time (its steps at most the
        planner's ``edge_progress_m``), how fast the MPC's reference pulls the trunk,
        along x, to where the selected gait γ puts it over its feet (γ's feet at the
        step's start placed on the feet as they stand), 1/s; the pull is at most
        0.1 m/s. 0 for none. Default 1/s (session 11). The reference is re-anchored at the measured
        state every MPC cycle, so a trunk left behind its feet after a crossing stays
        behind: marking time before the next gap it stood 8.5–13 cm further back than
        γ's posture (aligned 7401, both oracles; 3–6 cm while walking), its nominal steps
        stayed short, the crossing beyond the lead bound, until the time limit. Measured
        (both oracles, ``gvmpc``, seeds 7400–7499, see the README): a pull at every step
        (1/s) with the edge relief gave 78/85/90 (aligned/staggered/random) — it surged
        the crossings and hind feet swung short into gaps; the pull while marking time
        (1/s) gave 97/96/99 against 90/94/98 without it, with no timeouts (12 without).
        Full stack (seeds 7500–7539): 40/39/38 of 40 against 39/39/37 without, no
        timeouts (2 without), mean crossing speed 0.196 against 0.181 m/s.
    margin_m: edge margin of the oracle map, m (the camera map's is its segmentation's).
    start_region_x_m: x-range of the start platform already shrunk by the margin, m: the
        prior for ground the camera never sees (:mod:`stepstone.stack.sensing`); None
        for no prior. The run sets it from the course.
    pace_lead_max_m: how far the commanded progression (the trunk x the nominal steps are
        planned from) may run ahead of the trunk when the robot falls behind it, m: a robot
        marking time before a gap sees its nominal steps lengthen by up to this much, so
        the long crossing step becomes the plan (:meth:`StoneTrotController._paced_x`).
        Allowed [0, 0.5]; 0 plans from the trunk itself. Default 5 cm: on 12 courses
        where planning from the trunk marked time until the time limit or a stop, 11
        crossed; a 15 cm lead lengthened every crossing into two long steps whose
        0.7 m/s trunk surge left a hind swing short (12 of 12 fell into a gap).
    stop_hold_s: how long the robot stands after deciding to stop before it reports it, s.
    max_image_age_s: with the camera map, how long without a depth image the robot goes
        on stepping, s; past it (a lost camera stream) it stops rather than step on a map
        that no longer moves with it.
    max_velocity_std_mps: the estimator's velocity σ (largest axis) past which it stops,
        m/s: the filter has lost the observable part of its state. (Its position σ is no
        criterion: unobservable, it grows without bound — 0.25 m after ≈ 15 s of trot.)
        Default 0.08 m/s. Measured on full-stack random trials (seed 6101/6102, after
        0.5 s, when the prior (0.1 m/s) has settled: the check starts there): σ median
        0.010, largest 0.025 m/s nominal; largest 0.061 under 5 % of the
        foot switch samples flipped, 0.040 with the switches 30 ms late, ≤ 0.026 under
        the matrix's severe IMU, encoder and push faults. With every switch dead it
        passes 0.08 after ≈ 3 s (it was 0.3, ≈ 6 s: the robot had walked into a gap).
    keep_step_lengths: gait selection queries the library with its step-length
        correction (``GaitLibrary.query(keep_steps=True)``: the queried steps, their Δ
        and a base that travels Δ, instead of the plain blend, up to 3.6 cm off in Δ).
        Off by default: the stack was developed on the plain blend, and with the
        correction ``gvmpc`` crossed 78 of 100 random courses (seeds 7000–7099) against
        90 without it (McNemar p = 0.012; mostly hind feet in gaps).
    foot_line_follow: how far the feet's lines (the planner's nominal lateral positions,
        ±13 cm) follow the trunk's sideways offset from the course's centre line, in
        [0, 1]: 0 keeps them fixed on the course, 1 moves them with the trunk (the
        capture-point logic of the flat trot's Raibert footholds: a foot placed under a
        fixed line while the trunk has drifted lets it fall further away). Default 1.
        With fixed lines the footholds stay on the course while the trunk drifts 5–12 cm
        off them when it marks time before a gap, until the CoM leaves the stance
        diagonal and the trot falls sideways: 7 falls (6 of them roll) of 13 failures on
        random seeds 7100–7199. Measured with ``stepstone eval -t random -c gvmpc
        --trials 100 --seed 7200`` (seeds not used to choose these values): 99/100 with
        the lines following, the 12 cm band and the 15 cm lead bound, against 93/100
        with fixed lines, the 9 cm band and no lead bound (the defaults until session 9;
        0 vs 6 courses crossed by one only, McNemar p = 0.031; the 7 failures there were
        4 roll falls, 2 hind feet in gaps, 1 stop). Following alone (12 cm band, no lead
        bound) traded falls for hind feet in gaps: 85/100 against 87/100 on seeds
        7100–7199, the seeds these values were chosen on.
    max_no_contact_s: with the estimator, how long no foot switch may read contact
        before the robot stops, s: the trot always has two feet down, so a longer silence
        is failed switches (or wiring), and without contacts the filter has no leg
        odometry. Default 0.3 s (a trot step is 0.18 s). Allowed (0, 10].
    gyro_calibration_s: with the estimator, how long the robot stands on the start
        platform before its first step to calibrate the gyro, s: the mean reading at
        standstill is the bias (:mod:`stepstone.estimation.gyro_calibration`), and the
        filter restarts from the standing pose with it. Default 1 s (what an A1 does at
        power-on: an uncalibrated gyro, 0.01 rad/s, 0/50 → 49/50 on random courses,
        README, "Fault matrix at 50 trials per cell"; Table I unchanged with it, session
        16); 0 starts walking at once, with the filter's bias prior
        (``estimator.inekf.initial_gyro_bias_std``, sized for an IMU calibrated before
        the run). Allowed [0, 10].
    recentre_when_blocked: a plan on the foot lines that follow the trunk that would
        stop is planned once more on the course's own lines (``foot_line_follow`` 0), and
        taken if feasible: a trunk pushed sideways off the course moves its lines off the
        stones with it. Off by default (trials that never stop are unchanged either way).
    path_follow_footholds: how far, at each plan, the trunk's lateral path (the line the
        gait reference steers it back to, and the feet's lines around it) moves towards
        the middle of the front feet's planned footholds, in [0, 1]. 0 keeps the
        course's centre line *in the estimator's frame*: an estimator whose yaw drifts
        walks the real trunk off the stones' line (IMU noise ×3: 4–7 cm at 3 m), until a
        stone pair offset the other way is out of the feet's lateral reach. Following
        the footholds (1, the default) keeps the trunk between the stones it steps on,
        whatever frame the map is in. Measured with 1 on random courses 8100–8149 (not
        used to design it): IMU noise ×3 36/50 → 46/50 (McNemar p = 0.021), nominal
        47/50 → 49/50; and Table I with it (README, "Table I").
    path_max_offset_m: with ``path_follow_footholds``, the farthest the trunk's path may
        move from the course's centre line (in the state's frame), m; None (the default)
        does not bound it. The drift the path follows is 4–7 cm at 3 m under IMU noise
        ×3; a push of 5 N s moves the trunk ≈ 13 cm, and unbounded, the path then
        follows footholds the push put on one stone row (README, "Fault matrix on the
        path-following stack"). Allowed [0, 1].
    blocked_mark_time_steps: how many consecutive trot steps a plan that would stop may
        mark time instead (every foot re-planned with step length 0 about where it
        stands, on its own line, while the gait reference steers the trunk back to its
        path between the feet), before the controlled stop — only while the trunk is at
        least 4 cm off its path: a trunk pushed sideways moves the feet's lines off the
        stones ahead. 0 (the default) stops at once. Only trials that would stop change.
        Measured with 4 on the 28 stops of the fault matrix, Table I and the 0.5 m/s
        campaign (README, "Fault matrix"): 4 of the 5 push stops cross (the fifth still
        stops), but 8 other stops became falls or feet in gaps (5 of the 8 at 0.5 m/s):
        not safe beyond a push yet. Allowed [0, 20].
    contact_debounce_samples: how many consecutive foot-switch samples must agree before
        the controller and its estimator take a change of contact
        (:mod:`stepstone.stack.contact_filter`). Default 3 (a change is taken 4 ms late;
        2 % of samples flipped: 43/50 → 49/50 on random courses, README, "Fault matrix
        at 50 trials per cell"); 1 takes every sample. Allowed [1, 50].
    """

    trot: TrotControllerConfig = field(
        default_factory=lambda: TrotControllerConfig(
            reference="library", command=VelocityCommand(vx_mps=0.25)
        )
    )
    planner: FootstepPlannerConfig = field(default_factory=_stone_planner)
    state_source: str = "estimator"
    map_source: str = "camera"
    estimator: BaseEstimatorConfig = field(default_factory=_stone_estimator)
    camera: DepthCameraConfig = field(
        default_factory=lambda: DepthCameraConfig(width=212, height=120, rate_hz=15.0)
    )
    sensor_noise: SensorNoiseConfig | None = field(default_factory=SensorNoiseConfig.a1)
    segmentation: SegmentationConfig = field(
        default_factory=lambda: SegmentationConfig(max_drop_fraction=None)
    )
    self_filter: SelfFilterConfig = field(default_factory=SelfFilterConfig)
    margin_m: float = 0.05
    start_region_x_m: tuple[float, float] | None = (-0.6, 0.30)
    pace_lead_max_m: float = 0.05
    stop_hold_s: float = 1.0
    max_image_age_s: float = 0.5
    max_velocity_std_mps: float = 0.08
    max_no_contact_s: float = 0.3
    keep_step_lengths: bool = False
    foot_line_follow: float = 1.0
    support_gain_per_s: float = 1.0
    gyro_calibration_s: float = 1.0
    recentre_when_blocked: bool = False
    contact_debounce_samples: int = 3
    path_follow_footholds: float = 1.0
    blocked_mark_time_steps: int = 0
    path_max_offset_m: float | None = None

    def __post_init__(self) -> None:
        check_fields(self)
        if self.trot.reference != "library":
            raise ConfigError(
                f"trot.reference={self.trot.reference!r}: the stone trot selects gaits "
                "from the library; it must be 'library'"
            )
        check_choice("state_source", self.state_source, STATE_SOURCES)
        check_choice("map_source", self.map_source, MAP_SOURCES)
        check_range("margin_m", self.margin_m, 0.0, 0.5)
        check_range("stop_hold_s", self.stop_hold_s, 0.0, 10.0)
        check_range("pace_lead_max_m", self.pace_lead_max_m, 0.0, 0.5)
        check_range("max_velocity_std_mps", self.max_velocity_std_mps, 1e-3, 10.0)
        check_range("max_no_contact_s", self.max_no_contact_s, 1e-3, 10.0)
        check_range("max_image_age_s", self.max_image_age_s, 1e-3, 60.0)
        check_range("foot_line_follow", self.foot_line_follow, 0.0, 1.0)
        check_range("path_follow_footholds", self.path_follow_footholds, 0.0, 1.0)
        if self.path_max_offset_m is not None:
            check_range("path_max_offset_m", self.path_max_offset_m, 0.0, 1.0)
        check_range("gyro_calibration_s", self.gyro_calibration_s, 0.0, 10.0)
        check_range("contact_debounce_samples", self.contact_debounce_samples, 1, 50)
        check_range("blocked_mark_time_steps", self.blocked_mark_time_steps, 0, 20)
        check_range("support_gain_per_s", self.support_gain_per_s, 0.0, 20.0)
        if self.start_region_x_m is not None:
            lo, hi = (float(v) for v in self.start_region_x_m)
            if not lo < hi:
                raise ConfigError(f"start_region_x_m={self.start_region_x_m!r}: need lo < hi")

    @property
    def needs_oracle(self) -> bool:
        return self.state_source == "oracle" or self.map_source == "oracle"


def with_course(config: StoneTrotConfig, terrain_config: Any) -> StoneTrotConfig:
    """``config`` with the start prior set from a course's start platform (its extent
    along x, shrunk by the margin), and the sensor and camera noise seeded from the
    course's seed (each course its own noise; the same course, the same noise)."""
    front = float(terrain_config.start_front_x_m) - config.margin_m
    back = front - float(terrain_config.start_length_m) + 2 * config.margin_m
    seed = int(terrain_config.seed)
    noise = config.sensor_noise
    return replace(
        config,
        start_region_x_m=(back, front),
        camera=replace(config.camera, seed=seed),
        sensor_noise=None if noise is None else replace(noise, seed=seed),
    )


def stone_world_config(config: StoneTrotConfig, base: WorldConfig | None = None) -> WorldConfig:
    """The world a stone trot with ``config`` runs in: ``base`` (default
    ``WorldConfig()``) with ground truth for its oracles, its camera (for the camera map)
    and its sensor model, where ``base`` does not already set them."""
    world = base or WorldConfig()
    camera = world.camera or (config.camera if config.map_source == "camera" else None)
    return replace(
        world,
        oracle=world.oracle or config.needs_oracle,
        camera=camera,
        sensor_noise=world.sensor_noise or config.sensor_noise,
    )
