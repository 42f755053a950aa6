"""The Heuristic baseline's configuration (light: no controller code is imported with it).

:class:`HeuristicStoneConfig` is a :class:`~stepstone.stack.stones_config.StoneTrotConfig`
(the same sensing, map, stop rules and course prior, so the registry, the CLI's
``--oracle`` and :func:`~stepstone.stack.stones_config.with_course` treat it as the other
stone trots) whose trot is the nominal constant-velocity one, plus the search radius of
the nearest-steppable query.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from stepstone.control.mpc_types import MpcConfig
from stepstone.errors import ConfigError, check_fields, check_range
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.stack.stones_config import StoneTrotConfig
from stepstone.stack.trot_config import TrotControllerConfig


@dataclass(frozen=True)
class HeuristicStoneConfig(StoneTrotConfig):
    """Everything :class:`~stepstone.stack.heuristic.HeuristicStoneController` takes.

    trot: the trot underneath: its ``reference`` must be "nominal" (constant commanded CoM
        velocity, no library); default the Jacobian-linearised convex MPC as the paper's
        baseline ran it (motion_imitation's: ``mpc="convex-mi"``, one model from the
        measured state for the horizon, contacts held, f_z in [0.1, 10] m g, 0.025 s
        steps; :mod:`stepstone.control.convex_mpc_mi`), the fixed
        :class:`~stepstone.planning.gait_schedule.TrotConfig` schedule (QS 0.05 s, DS
        0.25 s), 0.25 m/s forward. Its ``raibert_gain_s`` is the Raibert gain k of
        ``p = p_hip + v T_stance / 2 + k (v − v_cmd)`` (default 0.03 s, motion_imitation's).
    search_radius_m: how far from the Raibert foothold the nearest steppable cell may lie,
        m, allowed [0, 0.5]; none within it (ground unseen, a wide gap) is the controlled
        stop. Default 0.15 m, the trot's stride at 0.25 m/s (0.25 m/s × 0.6 s): a cell
        farther than a stride from Raibert's point is another step, not a correction.

    The other fields are :class:`StoneTrotConfig`'s, with the same meaning and checks,
    except ``planner`` and the step-sequence options (``foot_line_follow``,
    ``keep_step_lengths``, ``recentre_when_blocked``, ``path_follow_footholds``,
    ``blocked_mark_time_steps``, ``support_gain_per_s``), which the heuristic does not use
    (it plans no step sequence and steers no path), and ``gyro_calibration_s``: it starts
    walking at once, as motion_imitation's does (default 0 here, to say so; the library
    stack's default stands 1 s first). It takes the debounced switches as they do.
    """

    trot: TrotControllerConfig = field(
        default_factory=lambda: TrotControllerConfig(
            mpc="convex-mi",
            mpc_config=MpcConfig(dt_s=0.025),  # motion_imitation's step (its horizon: 10)
            reference="nominal",
            command=VelocityCommand(vx_mps=0.25),
        )
    )
    search_radius_m: float = 0.15
    gyro_calibration_s: float = 0.0  # not used: the heuristic stands no calibration

    def __post_init__(self) -> None:
        check_fields(self)
        if self.trot.reference != "nominal":
            raise ConfigError(
                f"trot.reference={self.trot.reference!r}: the heuristic keeps a constant "
                "CoM velocity without motion libraries; it must be 'nominal'"
            )
        # The sensing and stop fields: StoneTrotConfig's own checks (with its library trot).
        StoneTrotConfig(
            **{f.name: getattr(self, f.name) for f in fields(StoneTrotConfig) if f.name != "trot"}
        )
        check_range("search_radius_m", self.search_radius_m, 0.0, 0.5)
