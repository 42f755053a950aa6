"""stepstone.perception: depth points → elevation map → steppable footholds.

Data flow (frames and units in each module's docstring; world frame z up, metres):

1. :func:`camera_points_to_world` — camera-frame depth points, the camera-in-body
   :class:`CameraExtrinsics` and a :class:`BasePose` (the InEKF estimate via
   :meth:`BasePose.from_estimate`, or ground truth via :meth:`BasePose.from_ground_truth`
   for the pose oracle) → a :class:`PointCloud` with per-point height variances
   (sensor model + pose uncertainty, Fankhauser et al. 2014).
2. :class:`ElevationMap` — robot-centric probabilistic height map in a circular buffer
   that follows the robot: per-cell Kalman fusion, Mahalanobis gating, re-initialisation,
   variance growth with motion; :meth:`ElevationMap.snapshot` → :class:`ElevationSnapshot`.
3. :func:`segment_steppable` — known, flat, smooth, in-band cells, shrunk by the 5 cm edge
   margin → :class:`Segmentation`.
4. :class:`FootholdMap` — frozen mask + heights: ``is_steppable``, ``nearest_steppable``
   (nothing steppable within the radius is an answer, not an error: ``found=False``, the
   nominal handed back, ``distance_m=inf``; NaN queries raise ``SensorError``).
5. Oracles: :func:`oracle_foothold_map`, :func:`oracle_snapshot` (the terrain's ground
   truth, for ``--oracle map``); the pose oracle is ``BasePose.from_ground_truth`` passed
   where the estimate would be (the map cannot tell).
6. Pictures: :func:`plot_foothold_map` (``stepstone.perception.plot``).

A typical frame::

    pose = BasePose.from_estimate(inekf.estimate())          # or .from_ground_truth(...)
    cloud = camera_points_to_world(points_cam, var_range_m2, extrinsics, pose)
    elevation_map.update(cloud, pose)
    seg = segment_steppable(elevation_map.snapshot(), reference_height_m=ground_z)
    footholds = FootholdMap.from_segmentation(seg)
    target = footholds.nearest_steppable(nominal_xy, search_radius_m=0.1)
"""

from stepstone.perception.elevation_map import (
    ElevationMap,
    ElevationMapConfig,
    ElevationSnapshot,
)
from stepstone.perception.footholds import FootholdMap, NearestFoothold
from stepstone.perception.fusion import FusionStats
from stepstone.perception.grid import GridGeometry, RollingGrid
from stepstone.perception.oracle import oracle_foothold_map, oracle_geometry, oracle_snapshot
from stepstone.perception.plot import plot_foothold_map
from stepstone.perception.points import (
    BasePose,
    CameraExtrinsics,
    PointCloud,
    camera_points_to_world,
)
from stepstone.perception.segmentation import (
    Segmentation,
    SegmentationConfig,
    erode_by_margin,
    segment_steppable,
)

__all__ = [
    "BasePose",
    "CameraExtrinsics",
    "ElevationMap",
    "ElevationMapConfig",
    "ElevationSnapshot",
    "FootholdMap",
    "FusionStats",
    "GridGeometry",
    "NearestFoothold",
    "PointCloud",
    "RollingGrid",
    "Segmentation",
    "SegmentationConfig",
    "camera_points_to_world",
    "erode_by_margin",
    "oracle_foothold_map",
    "oracle_geometry",
    "oracle_snapshot",
    "plot_foothold_map",
    "segment_steppable",
]
