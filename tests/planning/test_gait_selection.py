"""Gait selection: γ(l0, l1) per trot step from the library, as the MPC's reference."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.library import GaitLibrary, mirror_gait
from stepstone.library.step_lengths import SWING_LEGS
from stepstone.planning.gait_schedule import TrotConfig, TrotSchedule
from stepstone.planning.gait_selection import (
    SteppedGaitReference,
    nominal_steps,
    touchdown_offsets_x,
)
from stepstone.planning.nominal_reference import ReferenceConfig
from stepstone.robot.single_body import RigidBodyState


@pytest.fixture(scope="module")
def library() -> GaitLibrary:
    return GaitLibrary.load()


def _reference(library: GaitLibrary) -> SteppedGaitReference:
    return SteppedGaitReference(
        library, TrotSchedule(TrotConfig(ds_duration_s=0.15, qs_duration_s=0.03)), ReferenceConfig()
    )


def test_a_grid_point_selects_the_stored_gait(library: GaitLibrary) -> None:
    ref = _reference(library)
    key = (4, 2, 3, 1)  # l0 = (0.2, 0.0), l1 = (0.1, -0.1)
    v = library.grid.values
    gait = ref.select(0, np.array([v[4], v[2]]), np.array([v[3], v[1]]))
    stored = library.gait(key)
    np.testing.assert_array_equal(gait.coeffs, stored.coeffs)
    # Odd steps swing RL + FR first: the mirror of the library gait with sides swapped.
    odd = ref.select(1, np.array([v[4], v[2]]), np.array([v[3], v[1]]))
    np.testing.assert_array_equal(odd.coeffs, mirror_gait(library.gait((2, 4, 1, 3))).coeffs)


def test_the_reference_follows_the_gait_from_the_step_start(library: GaitLibrary) -> None:
    ref = _reference(library)
    gait = ref.select(3, np.array([0.1, 0.1]), np.array([0.1, 0.1]))
    start = 3 * ref.step_period_s
    here = RigidBodyState(np.array([1.0, 0.2, 0.3]), np.zeros(3), np.eye(3), np.zeros(3))
    traj = ref.trajectory(here, start)
    assert len(traj) == ref.config.horizon + 1
    np.testing.assert_allclose(traj[0].p_world[:2], here.p_world[:2])
    # Its velocities are γ's, phase by phase (the schedule's QS 0.03 s, DS 0.15 s).
    for k, state in enumerate(traj):
        t = k * ref.config.dt_s
        j, r = divmod(t, ref.step_period_s)
        phase = 2 * int(j) + (0 if r < 0.03 - 1e-9 else 1)
        frac = r / 0.03 if phase % 2 == 0 else (r - 0.03) / 0.15
        expect = gait.evaluate_in_phase(phase, min(frac, 1.0))
        np.testing.assert_allclose(state.v_world, expect.v_world, atol=1e-9)
    # Position differences are γ's displacement since the start.
    moved = traj[-1].p_world[0] - traj[0].p_world[0]
    g0, g1 = ref._gamma(start)[0], ref._gamma(start + 10 * ref.config.dt_s)[0]
    assert moved == pytest.approx(g1[0] - g0[0], abs=1e-12)
    assert moved > 0.1  # 0.5 s of a 0.28 m/s trot
    # The states are built without checks (trusted_state): they must still be what a
    # checked RigidBodyState is, read-only arrays of the right shapes, none shared.
    for state in traj:
        checked = RigidBodyState(state.p_world, state.v_world, state.R_world_body, state.omega_body)
        for name in ("p_world", "v_world", "R_world_body", "omega_body"):
            arr = getattr(state, name)
            assert arr.shape == getattr(checked, name).shape and arr.dtype == np.float64
            assert not arr.flags.writeable
    assert not np.shares_memory(traj[0].p_world, traj[1].p_world)


def test_the_support_correction_pulls_a_lagging_trunk_over_its_feet(
    library: GaitLibrary,
) -> None:
    """γ's trunk over γ's feet, placed on the feet as they stand: a CoM exactly there gets
    γ's own velocity; one behind it by e gets + gain·e in x (at most the limit), along
    the whole horizon; with gain 0 nothing changes."""
    ref = _reference(library)
    shift = 1.3  # the feet stand 1.3 m further along world x than γ's own feet
    gait = ref.select(
        2, np.array([0.1, 0.1]), np.array([0.1, 0.1]), feet_x_m=gait_feet_x(library) + shift
    )
    tau = 2 * ref.step_period_s + 0.05
    p_gamma = ref._gamma(tau)[0]
    com_x = p_gamma[0] + shift + ref._com_body[0]  # level trunk, heading 0

    def vx(lag_m: float, gain: float) -> list[float]:
        ref.support_gain_per_s = gain
        here = RigidBodyState(
            np.array([com_x - lag_m, 0.0, 0.3]), np.zeros(3), np.eye(3), np.zeros(3)
        )
        return [s.v_world[0] for s in ref.trajectory(here, tau)]

    plain = vx(0.0, 0.0)
    np.testing.assert_allclose(vx(0.0, 1.5), plain, atol=1e-12)
    np.testing.assert_allclose(vx(0.04, 0.0), plain, atol=1e-12)
    np.testing.assert_allclose(np.subtract(vx(0.04, 1.5), plain), 0.06, atol=1e-12)
    np.testing.assert_allclose(np.subtract(vx(-0.02, 1.5), plain), -0.03, atol=1e-12)
    np.testing.assert_allclose(np.subtract(vx(0.5, 1.5), plain), ref.max_support_speed_mps)
    assert gait.footholds_m.shape == (5, 4, 3)


def gait_feet_x(library: GaitLibrary) -> np.ndarray:
    """World x of the four feet at the start of γ((0.1, 0.1), (0.1, 0.1)), in γ's frame."""
    ref = _reference(library)
    return ref.select(2, np.array([0.1, 0.1]), np.array([0.1, 0.1])).footholds_m[0, :, 0]


def test_hold_is_a_standing_reference(library: GaitLibrary) -> None:
    ref = _reference(library)
    ref.select(0, np.array([0.1, 0.1]), np.array([0.1, 0.1]))
    ref.hold(0.28)
    here = RigidBodyState(np.array([1.0, 0.2, 0.3]), np.ones(3), np.eye(3), np.ones(3))
    for s in ref.trajectory(here, 0.1):
        np.testing.assert_array_equal(s.v_world, 0.0)
        np.testing.assert_array_equal(s.omega_body, 0.0)
        np.testing.assert_allclose(s.p_world[:2], [1.0, 0.2])
    with pytest.raises(ConfigError, match="select"):
        _reference(library).trajectory(here, 0.0)


def test_nominal_steps_place_each_foot_at_the_trunk_plus_its_offset(library: GaitLibrary) -> None:
    gait = library.query((0.1, 0.1), (0.1, 0.1)).gait
    offsets = touchdown_offsets_x(gait)
    # Front feet land ahead of the trunk, hind feet behind (hips at ±0.183 m).
    assert offsets[0] > 0.1 and offsets[1] > 0.1 and offsets[2] < -0.1 and offsets[3] < -0.1
    feet = np.array([0.18, 0.18, -0.18, -0.18])
    out = nominal_steps(feet, 0.0, 0, 4, 0.18, 0.18, 0.25, offsets)
    # Step 0 swings FL + RR, landing at trunk x 0.045 + offset.
    left, right = SWING_LEGS[0]
    assert out[0, 0] == pytest.approx(0.045 + offsets[left] - feet[left])
    assert out[0, 1] == pytest.approx(0.045 + offsets[right] - feet[right])
    # A foot's later steps follow the trunk: one trunk advance per two steps.
    assert out[2, 0] == pytest.approx(0.25 * 2 * 0.18)
    assert out[3, 1] == pytest.approx(0.25 * 2 * 0.18)


def test_a_gait_switch_is_continuous_in_velocity(library: GaitLibrary) -> None:
    # From equal 0.1 m steps to a long crossing (0.28 m, then 0.28 m): the new γ starts
    # at a different speed; the reference keeps the old one's at the switch and reaches
    # the new γ's after blend_s.
    ref = _reference(library)
    ref.select(0, np.array([0.1, 0.1]), np.array([0.1, 0.1]), tau_s=0.0)
    t_switch = ref.step_period_s
    here = RigidBodyState(np.array([1.0, 0.0, 0.3]), np.zeros(3), np.eye(3), np.zeros(3))
    before = ref.trajectory(here, t_switch)[0].v_world
    new = ref.select(1, np.array([0.28, 0.28]), np.array([0.28, 0.28]), tau_s=t_switch)
    jump = new.evaluate_in_phase(0, 0.0).v_world - before
    assert abs(jump[0]) > 0.1  # what the switch would be without the blend
    traj = ref.trajectory(here, t_switch)
    np.testing.assert_allclose(traj[0].v_world, before, atol=1e-12)
    later = ref.trajectory(here, t_switch + ref.blend_s)[0]
    np.testing.assert_allclose(later.v_world, ref._gamma(t_switch + ref.blend_s)[1], atol=1e-9)
    # Within the horizon the velocity changes by no more than the gait's own change.
    v = np.array([s.v_world[0] for s in traj])
    g = np.array([ref._gamma(t_switch + k * ref.config.dt_s)[1][0] for k in range(len(traj))])
    assert np.abs(np.diff(v)).max() <= np.abs(np.diff(g)).max() + abs(jump[0]) * 0.5
    # Without a selection time, no blend (as before).
    plain = _reference(library)
    plain.select(1, np.array([0.28, 0.28]), np.array([0.28, 0.28]))
    np.testing.assert_allclose(
        plain.trajectory(here, t_switch)[0].v_world, new.evaluate_in_phase(0, 0.0).v_world
    )


def test_selection_uses_the_step_correction_only_when_asked(library: GaitLibrary) -> None:
    """``keep_step_lengths`` (``StoneTrotConfig.keep_step_lengths``) selects the library's
    corrected query, whose Δ is the steps' own; off (the default), the plain blend."""
    from stepstone.library import complete_steps, cycle_displacement
    from stepstone.stack.stones_config import StoneTrotConfig

    l0, l1 = np.array([0.26, 0.30]), np.array([0.268, 0.271])
    delta = cycle_displacement(complete_steps(l0, l1))
    ref = _reference(library)
    assert ref.keep_step_lengths is StoneTrotConfig().keep_step_lengths is False
    plain = ref.select(0, l0, l1)
    assert abs(plain.delta_m - delta) > 0.02  # this query's blend is 3 cm short
    ref.keep_step_lengths = True
    kept = ref.select(0, l0, l1)
    assert kept.delta_m == pytest.approx(delta, abs=1e-12)
    np.testing.assert_array_equal(kept.coeffs, library.query(l0, l1).gait.coeffs)
