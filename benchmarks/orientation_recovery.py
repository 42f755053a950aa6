"""Orientation recovery: GVMPC vs the convex (Jacobian-linearised) baseline from tilted starts.

The paper argues (GVMPC section) that the geometric model "robustly stabilizes the robot
from a larger set of states" than the Euler-angle, small-roll/pitch linearisation of the
convex baseline. This benchmark puts both stance MPCs in the same trot controller
(:class:`stepstone.stack.trot.TrotController`, trotting in place, ground-truth state)
and starts the trunk tilted:

* **flat ground**: an initial tilt of A ∈ {10, 15, 20, 30, 35, 40, 45}° (``--angles``)
  about a horizontal world axis at azimuth α: A is the rotation angle (the geodesic
  distance from level on SO(3), i.e. the orientation error the GVMPC sees). α = 0° is
  pure roll, 90° pure pitch, 45° both (ZYX roll and pitch then each smaller than A: 45°
  at α = 45° is roll 35°, pitch 30°), and both signs of each, so 8 compass directions,
  plus ``--random-dirs`` (default 4) azimuths drawn from
  ``numpy.random.default_rng(--seed)``. ``--quick``: 4 directions (+roll, +pitch,
  -roll-pitch, +roll-pitch), no random ones.
* **15° slope** (``TerrainConfig(kind="slope", slope_deg=15)``, ``--slope-deg``): the
  trunk starts parallel to the slope (a robot put down standing on it, all feet on the
  face) facing heading ψ (0° = uphill, 180° = downhill; the 8 compass headings plus the
  random ones), so the initial error w.r.t. the controller's level reference is a 15° tilt
  about an axis that depends on ψ. ``--quick``: ψ ∈ {0, 90, 180}°.

How the tilted start is made: a :class:`TiltedWorld` subclass of ``World`` whose
``reset()`` does the normal reset, then writes the trunk quaternion (``qpos[3:7]``, wxyz)
and lowers or raises the trunk so that the lowest foot sphere just touches the surface
(zero gap, measured along the surface normal), with the joints at the nominal stance and
zero velocity, and calls ``mj_forward``. ``run_trial`` resets the world itself, so with
this subclass the readings it hands to ``controller.reset``, the first ``controller.step``
and the trial monitor all see the tilted state. (A wrapper controller that tilts the
world in its own ``reset`` would leave the run loop's first readings stale; an
``on_step`` perturbation would come after the first control step.) Nothing else about
the world or the controller changes, and both controllers get bit-identical starts.
A start whose placement puts a trunk, hip or thigh geom into the ground (a large nose-up
pitch: the rear thighs reach below the rear feet) is *infeasible*: no controller can act
before the monitor scores it a fall, so it is not run and is left out of the totals (the
table says how many); its clearance is measured with ``mujoco.mj_geomDistance``.

Recovered = the trial does not end in FALL or FOOT_IN_GAP within ``--duration`` s
(default 3) AND max(|roll|, |pitch|) < 5° (``--tol-deg``) over the last 0.5 s. Roll and
pitch are ZYX Euler angles of R_world_body, i.e. measured from *world level*, also on the
slope: the trot controller's reference orientation is level (roll = pitch = 0 in world,
whatever the ground), so that is the state a recovered controller holds; measuring from
the slope plane would count a controller that tracks its reference perfectly as 15° off.
The monitor's tilt limit is raised from 0.8 rad (45.8°, within 1° of the largest start, so
the first wobble of a 45° start would score as a fall) to ``MAX_TILT_RAD`` = 1.2 rad
(69°); a trunk, hip or thigh touching the ground still ends a trial as a fall at once, and
a trial that ends above 5° is not recovered anyway. On the slope the monitor's two height
checks measure from z = 0 (the highest top face) rather than from the surface under the
robot, so both are switched off there: foot-in-gap (``gap_depth_m = 0.5``; there are no
gaps, and a downhill foot on a 15° face is legitimately below z = -4 cm) and trunk-too-low
(``min_trunk_height_m = 0``; a robot that has drifted 0.5 m downhill is below z = 0.12 m
while standing). Instead, in every trial, the trunk coming within 0.12 m (the monitor's
default) of ``terrain.top_height`` under it counts as a fall, checked at every control step.

Caveat on the slope row: the trot controller (and both MPCs) assume flat ground at z = 0:
swing targets end at z = foot radius, the MPC's moment arms use foot z = 0, and the
height reference is world z. On a 15° face the uphill feet land early and the downhill
ones late, and the MPC is told the wrong contact heights, so the row tests both MPCs under
the same model mismatch, not orientation control alone.

Each trial builds its own world and controller in a worker process
(``ProcessPoolExecutor``, ``--workers``, default 2); trials are deterministic.

    python benchmarks/orientation_recovery.py [--quick] [--duration 3] [--workers 2]
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy: multi-threaded BLAS is slow here

import argparse
import math
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np

from stepstone.robot import a1
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.scoring import ScoringConfig
from stepstone.sim.types import FloatArray, OutcomeKind, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.trot import MPC_KINDS, TrotController, TrotControllerConfig
from stepstone.terrain import Terrain, TerrainConfig, make_terrain

ANGLES_DEG = (10.0, 15.0, 20.0, 30.0, 35.0, 40.0, 45.0)
COMPASS_DEG = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
QUICK_DIRECTIONS_DEG = (0.0, 90.0, 225.0, 315.0)
QUICK_HEADINGS_DEG = (0.0, 90.0, 180.0)
SETTLE_WINDOW_S = 0.5
FALL_PARTS = ("trunk", "imu_link", "hip", "shoulder", "thigh")
"""Robot bodies whose touching the ground is a fall (as in :mod:`stepstone.sim.scoring`)."""
MAX_TILT_RAD = 1.2  # the monitor's fall threshold here (its default 0.8 rad ≈ 45.8°)
FALLS = (OutcomeKind.FALL, OutcomeKind.FOOT_IN_GAP)
MIN_TRUNK_HEIGHT_M = ScoringConfig().min_trunk_height_m  # above the surface under it
INFEASIBLE = "infeasible"


def quat_axis_angle(axis: FloatArray, angle_rad: float) -> FloatArray:
    """Unit quaternion (w, x, y, z) of a rotation by ``angle_rad`` about unit ``axis``."""
    u = np.asarray(axis, dtype=np.float64)
    u = u / np.linalg.norm(u)
    return np.concatenate([[math.cos(0.5 * angle_rad)], math.sin(0.5 * angle_rad) * u])


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product a ⊗ b of (w, x, y, z) quaternions (apply b first, then a)."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    return out


class TiltedWorld(World):
    """A :class:`World` whose ``reset()`` starts the trunk at ``quat_wxyz`` (see module
    docstring), its lowest foot just touching the surface, at rest.

    ``start_clearance_m`` is then the smallest distance from a trunk, hip or thigh geom
    to the terrain (negative: it is in the ground), and ``lowest_part`` that geom's name.
    """

    def __init__(self, terrain: Terrain, config: WorldConfig, quat_wxyz: FloatArray) -> None:
        self.quat_wxyz = np.asarray(quat_wxyz, dtype=np.float64) / np.linalg.norm(quat_wxyz)
        self.start_clearance_m = math.inf
        self.lowest_part = ""
        super().__init__(terrain, config)  # World.__init__ calls reset()

    def _clearance(self) -> tuple[float, str]:
        m, d = self.model, self.data
        terrain_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0]
        best, name = math.inf, ""
        for g in range(m.ngeom):
            body = m.body(int(m.geom_bodyid[g])).name
            if not any(body == p or body.endswith(f"_{p}") for p in FALL_PARTS):
                continue
            if not (m.geom_contype[g] or m.geom_conaffinity[g]):
                continue  # visual only
            for e in terrain_geoms:
                dist = float(mujoco.mj_geomDistance(m, d, g, e, 1.0, None))
                if dist < best:
                    best, name = dist, m.geom(g).name
        return best, name

    def reset(self, q_joints: FloatArray | None = None) -> SensorReadings:
        super().reset(q_joints)
        m, d = self.model, self.data
        d.qpos[3:7] = self.quat_wxyz
        cos_slope = math.cos(self.terrain.slope_rad)
        for _ in range(2):  # the second pass only removes rounding
            mujoco.mj_forward(m, d)
            feet = self.ground_truth().p_feet_world
            ground = self.terrain.top_height(feet[:, :2])
            gap = (feet[:, 2] - ground) * cos_slope - a1.FOOT_RADIUS_M  # along the normal
            d.qpos[2] -= float(gap.min()) / cos_slope
        mujoco.mj_forward(m, d)
        self.start_clearance_m, self.lowest_part = self._clearance()
        return self.readings()


@dataclass(frozen=True)
class TrialSpec:
    """One trial: which MPC, which row of the table, and the start."""

    mpc: str
    row: str  # e.g. "20°" or "slope 15°"
    direction_deg: float  # tilt azimuth (flat) or heading (slope)
    tilt_deg: float
    slope_deg: float  # 0: flat ground
    duration_s: float
    tol_deg: float


@dataclass(frozen=True)
class TrialOutcome:
    spec: TrialSpec
    recovered: bool
    kind: str
    reason: str
    final_tilt_deg: float  # max |roll|, |pitch| over the settle window (nan if it fell)
    wall_s: float
    drift_m: float = math.nan  # horizontal distance of the trunk from its start at the end


def start_quat(spec: TrialSpec) -> FloatArray:
    """The trunk's initial orientation for ``spec``."""
    a = math.radians(spec.direction_deg)
    if spec.slope_deg > 0.0:
        # Parallel to the face (rising along +x: about +y by -slope), heading a.
        q_slope = quat_axis_angle(np.array([0.0, 1.0, 0.0]), -math.radians(spec.slope_deg))
        return quat_mul(q_slope, quat_axis_angle(np.array([0.0, 0.0, 1.0]), a))
    axis = np.array([math.cos(a), math.sin(a), 0.0])  # 0: roll, 90: pitch
    return quat_axis_angle(axis, math.radians(spec.tilt_deg))


def run_one(spec: TrialSpec) -> TrialOutcome:
    """Build a world and a trot controller for ``spec`` and run it (in a worker process)."""
    t0 = time.perf_counter()
    if spec.slope_deg > 0.0:
        terrain = make_terrain(TerrainConfig(kind="slope", slope_deg=spec.slope_deg))
        # Both height checks measure from z = 0, not the local surface: switch them off.
        scoring = ScoringConfig(max_tilt_rad=MAX_TILT_RAD, gap_depth_m=0.5, min_trunk_height_m=0)
    else:
        terrain = make_terrain(TerrainConfig(kind="flat"))
        scoring = ScoringConfig(max_tilt_rad=MAX_TILT_RAD)
    world = TiltedWorld(terrain, WorldConfig(oracle=True), start_quat(spec))
    if world.start_clearance_m < 0.0:
        depth_mm = -1e3 * world.start_clearance_m
        reason = f"{world.lowest_part} starts {depth_mm:.1f} mm in the ground"
        return TrialOutcome(spec, False, INFEASIBLE, reason, math.nan, time.perf_counter() - t0)
    controller = TrotController(TrotControllerConfig(mpc=spec.mpc))
    settle_from = spec.duration_s - SETTLE_WINDOW_S
    tilts: list[float] = []
    low_at: list[float] = []  # times the trunk was too low over the surface under it
    p0 = world.data.qpos[0:2].copy()

    def watch(w: World) -> None:
        base = w.base_state()
        if base.p_world[2] - float(terrain.top_height(base.p_world[:2])) < MIN_TRUNK_HEIGHT_M:
            low_at.append(w.t_s)
        if w.t_s >= settle_from - 1e-9:
            roll, pitch, _ = base.roll_pitch_yaw()
            tilts.append(max(abs(roll), abs(pitch)))

    run = RunConfig(duration_s=spec.duration_s, record=False, scoring=scoring)
    outcome = run_trial(world, controller, run, on_step=watch).outcome
    kind, reason = str(outcome.kind), outcome.reason
    fell = outcome.kind in FALLS
    if low_at and (not fell or low_at[0] < outcome.duration_s):
        fell, kind, reason = True, str(OutcomeKind.FALL), f"trunk too low at {low_at[0]:.2f} s"
    final = math.degrees(max(tilts)) if tilts and not fell else math.nan
    recovered = not fell and bool(tilts) and final < spec.tol_deg
    drift = float(np.linalg.norm(world.data.qpos[0:2] - p0))
    wall = time.perf_counter() - t0
    return TrialOutcome(spec, recovered, kind, reason, final, wall, drift)


def make_specs(args: argparse.Namespace) -> list[TrialSpec]:
    """Every trial of the table, both controllers, in a fixed order."""
    rng = np.random.default_rng(args.seed)
    extra = () if args.quick else tuple(float(v) for v in rng.uniform(0, 360, args.random_dirs))
    directions = QUICK_DIRECTIONS_DEG if args.quick else COMPASS_DEG + extra
    extra_h = () if args.quick else tuple(float(v) for v in rng.uniform(0, 360, args.random_dirs))
    headings = QUICK_HEADINGS_DEG if args.quick else COMPASS_DEG + extra_h
    specs: list[TrialSpec] = []
    for mpc in MPC_KINDS:
        for angle in args.angles:
            for d in directions:
                specs.append(
                    TrialSpec(mpc, f"{angle:g}°", d, angle, 0.0, args.duration, args.tol_deg)
                )
        if args.slope_deg > 0.0:
            row = f"slope {args.slope_deg:g}°"
            for h in headings:
                spec = TrialSpec(
                    mpc, row, h, args.slope_deg, args.slope_deg, args.duration, args.tol_deg
                )
                specs.append(spec)
    return specs


def print_table(results: list[TrialOutcome], rows: list[str]) -> None:
    """Rows × controllers: recovered/feasible starts and the median final tilt of the trials
    that did not fall; a row with infeasible starts says how many were left out."""
    cells: dict[tuple[str, str], list[TrialOutcome]] = defaultdict(list)
    for r in results:
        cells[(r.spec.row, r.spec.mpc)].append(r)
    head = "".join(f"{mpc:>24}" for mpc in MPC_KINDS)
    print(f"{'initial tilt':<14}{head}")
    print(f"{'':<14}" + "".join(f"{'recovered  (med. final)':>24}" for _ in MPC_KINDS))
    for row in rows:
        parts = []
        for mpc in MPC_KINDS:
            cell = [r for r in cells[(row, mpc)] if r.kind != INFEASIBLE]
            ok = sum(r.recovered for r in cell)
            finals = [r.final_tilt_deg for r in cell if not math.isnan(r.final_tilt_deg)]
            med = f"{np.median(finals):.1f}°" if finals else "-"
            parts.append(f"{f'{ok}/{len(cell)}':>14}  ({med:>6})")
        n_bad = sum(r.kind == INFEASIBLE for r in cells[(row, MPC_KINDS[0])])
        note = f"   ({n_bad} infeasible start{'s' * (n_bad > 1)} left out)" if n_bad else ""
        print(f"{row:<14}" + "".join(parts) + note)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="4 directions, 3 slope headings")
    parser.add_argument("--angles", type=float, nargs="+", default=list(ANGLES_DEG))
    parser.add_argument("--slope-deg", type=float, default=15.0, help="0: no slope row")
    parser.add_argument("--duration", type=float, default=3.0, help="seconds per trial")
    parser.add_argument("--tol-deg", type=float, default=5.0, help="recovered: tilt below")
    parser.add_argument("--random-dirs", type=int, default=4, help="seeded extra directions")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--verbose", action="store_true", help="print every trial")
    args = parser.parse_args()
    if args.duration <= SETTLE_WINDOW_S:
        parser.error(f"--duration must exceed the {SETTLE_WINDOW_S} s settle window")

    specs = make_specs(args)
    print(
        f"orientation recovery: trot in place {args.duration:g} s, ground-truth state, "
        f"recovered = no fall and |roll|,|pitch| < {args.tol_deg:g}° (world level) over the "
        f"last {SETTLE_WINDOW_S:g} s; {len(specs)} trials on {args.workers} workers"
    )
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(run_one, specs))
    wall = time.perf_counter() - t0
    if args.verbose:
        for r in results:
            s = r.spec
            print(
                f"  {s.mpc:<7}{s.row:<11}dir {s.direction_deg:6.1f}°  "
                f"{'ok  ' if r.recovered else 'FAIL'} {r.kind:<12}{r.final_tilt_deg:6.1f}°  "
                f"drift {r.drift_m:4.2f} m  {r.reason}  ({r.wall_s:.1f} s)"
            )
    rows = list(dict.fromkeys(s.row for s in specs))
    print_table(results, rows)
    cpu = sum(r.wall_s for r in results)
    print(f"total wall time {wall:.1f} s ({cpu:.1f} s summed over trials)")


if __name__ == "__main__":
    main()
