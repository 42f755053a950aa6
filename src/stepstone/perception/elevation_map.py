"""Robot-centric probabilistic elevation map (Fankhauser et al. 2014, 2018).

A world-aligned grid of cells (x forward, y left, z up, m) whose window follows the
robot: before each frame the window is re-centred ``center_offset_body_m`` ahead of the
base (rotated by the base's yaw) by whole cells, in a circular buffer
(:class:`~stepstone.perception.grid.RollingGrid`), so nothing is copied and only the
cells that wrap around are cleared; cells the camera no longer sees (behind the robot,
under it) keep their data while they stay inside the window.

Per frame (:meth:`ElevationMap.update`):

1. *motion noise* (Fankhauser 2014, Sec. III-B, simplified to a random walk): every
   cell's variance grows by ``motion_noise_m2_per_m · |Δp| + motion_noise_m2_per_rad · |Δθ|``
   for the base displacement ``Δp`` (m) and rotation angle ``Δθ`` (rad) since the
   previous frame, so old cells become less certain as the robot moves; a cell whose
   variance passes ``max_variance_m2`` is forgotten;
2. *fusion* of the frame's world points (:mod:`stepstone.perception.fusion`: per-cell
   Kalman update in information form, Mahalanobis gate, seeding from the highest
   cluster of points, re-initialisation after ``reinit_after_frames`` frames in which a
   cell accepted nothing or when a consistent higher surface appears), plus the per-cell
   evidence the segmentation uses for sharp edges (which quadrants around the centre hold
   accepted points; how many points fell below the cell's level).

The pose passed in decides the frame: the InEKF estimate normally, ground truth for the
pose oracle (:meth:`~stepstone.perception.points.BasePose.from_ground_truth`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError, check_fields, check_range
from stepstone.perception.fusion import CellLayers, FusionStats, fuse_points
from stepstone.perception.grid import GridGeometry, RollingGrid, as_xy
from stepstone.perception.points import BasePose, PointCloud

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class ElevationMapConfig:
    """Settings of :class:`ElevationMap` (lengths m, variances m²).

    Attributes:
        resolution_m: cell side. Allowed [0.005, 0.2]. Default 1.25 cm: the 5 cm edge
            margin is a whole number (4) of cells, so the eroded mask does not depend on
            where an edge falls inside a cell.
        length_x_m, length_y_m: window size along world x and y. Allowed [0.2, 20].
        center_offset_body_m: window centre relative to the base in the yaw-only body
            frame (x ahead, y left). Each allowed [-5, 5]. Default 0.4 m ahead: the camera
            sees 0.3–1.6 m ahead, the hind feet are 0.2 m behind.
        mahalanobis_gate: squared Mahalanobis distance above which a point is rejected
            (9 = 3 σ). Allowed [1, 1e4].
        reinit_after_frames: consecutive frames in which a cell received points but
            accepted none, after which it is re-seeded. Allowed [1, 1000].
        min_variance_m2: floor of a cell's variance. Allowed [0, 1e-2].
        max_variance_m2: a cell whose variance grows past this is forgotten. Allowed
            (0, 10].
        motion_noise_m2_per_m: variance added per metre the base moves along the ground
            (horizontally: the trunk's bobbing adds none). Allowed [0, 1].
        motion_noise_m2_per_rad: variance added per radian the base turns about the
            vertical (yaw: its rocking in roll and pitch adds none). Allowed [0, 1].
        motion_noise_step_m, motion_noise_step_rad: the motion is counted in steps of at
            least this distance (or yaw), from the pose where it was last counted: a trunk
            that sways by a centimetre about its way, or wobbles in yaw by the trot's
            ±2°, adds nothing. Allowed [0, 1].
        quadrant_max_xy_std_cells: a point tells on which side of its cell's centre the
            cell's level lies (``ElevationSnapshot.covers_center``) only if its horizontal
            std (``PointCloud.var_xy_m2``) is at most this many cells. Allowed [0, 10].
    """

    resolution_m: float = 0.0125
    length_x_m: float = 2.4
    length_y_m: float = 2.4
    center_offset_body_m: tuple[float, float] = (0.4, 0.0)
    mahalanobis_gate: float = 9.0
    reinit_after_frames: int = 3
    min_variance_m2: float = 1e-8
    max_variance_m2: float = 0.05**2
    motion_noise_m2_per_m: float = 1e-4
    motion_noise_m2_per_rad: float = 1e-4
    motion_noise_step_m: float = 0.03
    motion_noise_step_rad: float = 0.1
    quadrant_max_xy_std_cells: float = 0.2

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("resolution_m", self.resolution_m, 0.005, 0.2)
        check_range("length_x_m", self.length_x_m, 0.2, 20.0)
        check_range("length_y_m", self.length_y_m, 0.2, 20.0)
        if len(self.center_offset_body_m) != 2:
            raise ConfigError(f"center_offset_body_m={self.center_offset_body_m!r}: need (x, y)")
        for v in self.center_offset_body_m:
            check_range("center_offset_body_m", v, -5.0, 5.0)
        check_range("mahalanobis_gate", self.mahalanobis_gate, 1.0, 1e4)
        if isinstance(self.reinit_after_frames, bool) or not isinstance(
            self.reinit_after_frames, int
        ):
            raise ConfigError(f"reinit_after_frames={self.reinit_after_frames!r} must be an int")
        check_range("reinit_after_frames", self.reinit_after_frames, 1, 1000)
        check_range("min_variance_m2", self.min_variance_m2, 0.0, 1e-2)
        check_range("max_variance_m2", self.max_variance_m2, 1e-12, 10.0)
        check_range("motion_noise_m2_per_m", self.motion_noise_m2_per_m, 0.0, 1.0)
        check_range("motion_noise_m2_per_rad", self.motion_noise_m2_per_rad, 0.0, 1.0)
        check_range("motion_noise_step_m", self.motion_noise_step_m, 0.0, 1.0)
        check_range("motion_noise_step_rad", self.motion_noise_step_rad, 0.0, 1.0)
        check_range("quadrant_max_xy_std_cells", self.quadrant_max_xy_std_cells, 0.0, 10.0)

    @property
    def shape(self) -> tuple[int, int]:
        """(n_x, n_y) cells of the window."""
        h = self.resolution_m
        return (max(1, round(self.length_x_m / h)), max(1, round(self.length_y_m / h)))


@dataclass(frozen=True)
class ElevationSnapshot:
    """A world-aligned copy of the map, indexed as ``geometry``: ``height`` (n_x, n_y) m
    (NaN unknown), ``variance`` m² (inf unknown), ``known`` bool, and ``covers_center``
    bool: the points the cell accepted span a box around its centre (the cell's level is
    the level *at* its centre, not only somewhere in the cell), and ``drop_fraction``:
    the fraction of its points that fell below its level, of ``n_below`` points (0
    without data; see :mod:`stepstone.perception.fusion`), and ``below_quadrants``
    (uint8 bits 0-3: the quadrants x-y-, x+y-, x-y+, x+y+ around the centre that hold
    such points; bit 4: one too vaguely placed to tell; ``None``: not recorded), and
    ``viewpoint_xy`` / ``heading_rad``: the base's world xy (m) and heading (rad) at the
    latest frame (``None``: not known), from which the segmentation tells a stone's far,
    occluded edges (:mod:`stepstone.perception.edges`), and ``vague``: the cell accepted
    a point whose horizontal position was too uncertain to place inside it (None: not
    recorded), so its extent is known no better than that."""

    geometry: GridGeometry
    height: FloatArray
    variance: FloatArray
    known: BoolArray
    covers_center: BoolArray
    drop_fraction: FloatArray
    n_below: NDArray[np.int32]
    below_quadrants: NDArray[np.uint8] | None = None
    viewpoint_xy: tuple[float, float] | None = None
    heading_rad: float = 0.0
    vague: BoolArray | None = None

    def height_at(self, xy_world: ArrayLike) -> FloatArray:
        """Height (...) at world points (..., 2), m; NaN where unknown or off the grid."""
        return self.geometry.sample(self.height, xy_world, np.nan)


_FORGET = {"height": np.nan, "streak": 0, "above_streak": 0, "quadrants": 0}
_FORGET |= {"n_accepted": 0, "n_below": 0, "below_quadrants": 0}


_LAYERS = (
    "height",
    "variance",
    "streak",
    "above_streak",
    "quadrants",
    "n_accepted",
    "n_below",
    "below_quadrants",
)


class ElevationMap:
    """The map (see the module docstring). Not thread-safe."""

    def __init__(self, config: ElevationMapConfig | None = None) -> None:
        self.config = config or ElevationMapConfig()
        layers: dict[str, tuple[type[np.generic], float]] = {
            "height": (np.float64, np.nan),
            "variance": (np.float64, np.inf),
            "streak": (np.int32, 0),
            "above_streak": (np.int32, 0),
            "quadrants": (np.uint8, 0),
            "n_accepted": (np.int32, 0),
            "n_below": (np.int32, 0),
            "below_quadrants": (np.uint8, 0),
        }
        self._grid = RollingGrid(self.config.resolution_m, self.config.shape, layers)
        self._last_pose: BasePose | None = None
        self._noise_anchor: BasePose | None = None  # where the motion noise last counted
        self.n_frames = 0

    def reset(self) -> None:
        """Forget every cell and the last pose."""
        self._grid.clear()
        self._last_pose = self._noise_anchor = None
        self.n_frames = 0

    @property
    def geometry(self) -> GridGeometry:
        """The current window (indexing of :meth:`snapshot`'s arrays)."""
        return self._grid.geometry

    def window_start_for(self, pose: BasePose) -> tuple[int, int]:
        """World lattice index of the window's min corner for a base pose."""
        c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
        ox, oy = self.config.center_offset_body_m
        cx = pose.p_world[0] + c * ox - s * oy
        cy = pose.p_world[1] + s * ox + c * oy
        h, (nx, ny) = self.config.resolution_m, self.config.shape
        return (round(cx / h - nx / 2), round(cy / h - ny / 2))

    def move_with(self, pose: BasePose) -> int:
        """Re-centre on ``pose`` and add the motion noise of the way travelled; returns the
        number of cells cleared by the move."""
        if self._last_pose is None:
            self._grid.clear()
            self._grid.start = self.window_start_for(pose)
            self._last_pose = self._noise_anchor = pose
            return 0
        cleared = self._grid.move_to(self.window_start_for(pose))
        self._last_pose = pose
        # The drift the noise stands for is the pose's unobservable part: position along
        # the ground and yaw. Roll, pitch and height are observed (gravity, the legs). And
        # it grows with the way travelled, not with the trunk's sway from step to step:
        # the motion is counted from an anchor pose, moved on once the base is
        # ``motion_noise_step_m`` (or ``_rad``) away from it. Counted frame by frame
        # in 3-D, a slow 20 s trot over 1.5 m of stones added the noise of 4 m and
        # forgot the stones its hind feet were about to use.
        anchor = self._noise_anchor
        assert anchor is not None
        cfg = self.config
        dist = math.dist(pose.p_world[:2].tolist(), anchor.p_world[:2].tolist())
        angle = abs(math.remainder(pose.yaw_rad - anchor.yaw_rad, math.tau))
        if dist < cfg.motion_noise_step_m and angle < cfg.motion_noise_step_rad:
            return cleared
        self._noise_anchor = pose
        noise = cfg.motion_noise_m2_per_m * dist + cfg.motion_noise_m2_per_rad * angle
        var = self._grid.layers["variance"]
        if noise > 0.0:
            var += noise  # inf stays inf
            forget = var > cfg.max_variance_m2
            if forget.any():  # rare: only cells left unobserved for a long walk
                var[forget] = np.inf
                for name, fill in _FORGET.items():
                    self._grid.layers[name][forget] = fill
        return cleared

    def integrate(self, cloud: PointCloud) -> FusionStats:
        """Fuse world points into the current window (no move, no motion noise)."""
        xyz = cloud.xyz_world
        cfg = self.config
        inside, flat, quadrant = self._grid.locate(xyz)
        everything = inside.size == len(cloud)  # the usual case: no gathers

        def pick(values: FloatArray) -> FloatArray:
            return values if everything else values[inside]

        if cloud.var_xy_m2 is not None:
            # Only points placed to within a fraction of a cell say where the level is.
            vague = pick(cloud.var_xy_m2) > (cfg.quadrant_max_xy_std_cells * cfg.resolution_m) ** 2
            quadrant = np.where(vague, np.uint8(4), quadrant)
        g = self._grid.layers
        layers = CellLayers(
            *(g[n].reshape(-1) for n in _LAYERS),
        )
        n_acc, n_rej, n_new, n_reinit = fuse_points(
            layers,
            flat,
            pick(xyz[:, 2]),
            pick(cloud.var_z_m2),
            quadrant,
            cfg.mahalanobis_gate,
            cfg.reinit_after_frames,
            cfg.min_variance_m2,
        )
        self.n_frames += 1
        return FusionStats(len(cloud), int(inside.size), n_acc, n_rej, n_new, n_reinit)

    def update(self, cloud: PointCloud, pose: BasePose) -> FusionStats:
        """One frame: :meth:`move_with` ``pose`` (the pose the points were transformed
        with), then :meth:`integrate` ``cloud``."""
        self.move_with(pose)
        return self.integrate(cloud)

    def _sample(self, name: str, xy_world: ArrayLike, outside: float) -> FloatArray:
        xy = as_xy(xy_world)
        flat, inside = self._grid.storage_index(xy.reshape(-1, 2))
        values = self._grid.layers[name].reshape(-1)[flat]
        return np.where(inside, values, outside).reshape(xy.shape[:-1])

    def height_at(self, xy_world: ArrayLike) -> FloatArray:
        """Height (...) at world points (..., 2), m; NaN where unknown or off the window."""
        return self._sample("height", xy_world, np.nan)

    def variance_at(self, xy_world: ArrayLike) -> FloatArray:
        """Height variance (...) at world points (..., 2), m²; inf where unknown or off."""
        return self._sample("variance", xy_world, np.inf)

    def snapshot(self) -> ElevationSnapshot:
        """World-aligned copies of height, variance and the known mask (see
        :class:`ElevationSnapshot`), e.g. for segmentation and plots."""
        height = np.asarray(self._grid.dense("height"), dtype=np.float64)
        variance = np.asarray(self._grid.dense("variance"), dtype=np.float64)
        q = self._grid.dense("quadrants")
        # Accepted points on both sides of the centre along x (bits 0|2 and 1|3) and y.
        covers = ((q & 5) > 0) & ((q & 10) > 0) & ((q & 3) > 0) & ((q & 12) > 0)
        n_acc = self._grid.dense("n_accepted").astype(np.float64)
        n_below = np.asarray(self._grid.dense("n_below"), dtype=np.int32)
        drop = n_below / np.maximum(n_acc + n_below, 1.0)
        below_q = np.asarray(self._grid.dense("below_quadrants"), dtype=np.uint8)
        known = np.isfinite(variance)
        vague = (q & 16) > 0
        for arr in (height, variance, known, covers, drop, n_below, below_q, vague):
            arr.setflags(write=False)
        last = self._last_pose
        view = None if last is None else (float(last.p_world[0]), float(last.p_world[1]))
        heading = 0.0 if last is None else last.yaw_rad
        return ElevationSnapshot(
            self.geometry,
            height,
            variance,
            known,
            covers,
            drop,
            n_below,
            below_q,
            view,
            heading,
            vague,
        )
