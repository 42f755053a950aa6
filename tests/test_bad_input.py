"""The reproductions of issue 14 part 2, items 1 and 8, through the Python API.

Before: ``WorldConfig(spawn_xy_m=(0.0, nan))`` made MuJoCo segfault (exit 139) when the
world was built; ``RunConfig(duration_s="2")`` and ``spawn_xy_m=("a", "b")`` were
accepted; ``numpy>=1.26`` was pinned while ``savez_compressed(allow_pickle=...)`` is new
in numpy 2.2 (older releases store the keyword as an extra array).
"""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stepstone.control.mpc_types import MpcConfig
from stepstone.control.standing import StandingConfig
from stepstone.control.swing import SwingConfig
from stepstone.errors import ConfigError, StepstoneError, check_int, check_real, check_vector
from stepstone.estimation.base_estimator import BaseEstimatorConfig
from stepstone.experiments.perception_run import PerceptionRunSpec
from stepstone.experiments.single_run import RunSpec
from stepstone.perception.elevation_map import ElevationMapConfig
from stepstone.perception.segmentation import SegmentationConfig
from stepstone.planning.footstep_types import FootstepPlannerConfig
from stepstone.planning.gait_schedule import TrotConfig
from stepstone.planning.nominal_reference import ReferenceConfig, VelocityCommand
from stepstone.sim.depth_config import DepthCameraConfig
from stepstone.sim.depth_noise import DepthNoiseConfig
from stepstone.sim.log import LOG_FIELDS, TrialLog, load_log
from stepstone.sim.loop import RunConfig
from stepstone.sim.scoring import ScoringConfig
from stepstone.sim.video import VideoConfig
from stepstone.sim.world import WorldConfig
from stepstone.stack.trot_config import TrotControllerConfig
from stepstone.terrain import TerrainConfig

ROOT = Path(__file__).resolve().parents[1]


def test_a_nan_spawn_point_is_refused_instead_of_crashing_mujoco() -> None:
    script = (
        "from stepstone.errors import ConfigError\n"
        "from stepstone.sim.world import World, WorldConfig\n"
        "from stepstone.terrain import TerrainConfig, make_terrain\n"
        "try:\n"
        "    World(make_terrain(TerrainConfig(kind='aligned')),"
        " WorldConfig(spawn_xy_m=(0.0, float('nan'))))\n"
        "except ConfigError as exc:\n"
        "    print('refused:', exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert done.returncode == 0, done  # 139 (SIGSEGV) before
    assert b"refused: spawn_xy_m" in done.stdout


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (RunConfig, {"duration_s": "2"}, "duration_s"),
        (RunConfig, {"record": "yes"}, "record"),
        (RunConfig, {"scoring": {"gap_depth_m": 0.1}}, "scoring"),
        (WorldConfig, {"spawn_xy_m": ("a", "b")}, "spawn_xy_m"),
        (WorldConfig, {"spawn_xy_m": (0.0, float("inf"))}, "spawn_xy_m"),
        (WorldConfig, {"spawn_xy_m": (1e6, 0.0)}, "spawn_xy_m"),
        (WorldConfig, {"oracle": 1}, "oracle"),
        (TerrainConfig, {"kind": ["aligned"]}, "kind"),
        (TerrainConfig, {"friction": True}, "friction"),
        (ScoringConfig, {"max_tilt_rad": "0.8"}, "max_tilt_rad"),
        (DepthCameraConfig, {"camera": 3}, "camera"),
        (DepthCameraConfig, {"robot_mask": "no"}, "robot_mask"),
        (DepthNoiseConfig, {"focal_px": "200"}, "focal_px"),
        (VideoConfig, {"fps": "30"}, "fps"),
        (StandingConfig, {"gravity_compensation": "off"}, "gravity_compensation"),
        (MpcConfig, {"horizon": 10.5}, "horizon"),
        (MpcConfig, {"q_weights": ("a",) * 12}, "q_weights"),
        (MpcConfig, {"force_form": None}, "force_form"),
        (SwingConfig, {"kp": (1.0, 2.0, float("nan"))}, "kp"),
        (TrotConfig, {"ds_duration_s": "0.25"}, "ds_duration_s"),
        (ReferenceConfig, {"centrifugal": "true"}, "centrifugal"),
        (VelocityCommand, {"vx_mps": "0.5"}, "vx_mps"),
        (TrotControllerConfig, {"command": (0.5, 0.0)}, "command"),
        (TrotControllerConfig, {"library_path": 7}, "library_path"),
        (ElevationMapConfig, {"center_offset_body_m": ("x", 0.0)}, "center_offset_body_m"),
        (SegmentationConfig, {"boundary_needs_center": 1}, "boundary_needs_center"),
        (BaseEstimatorConfig, {"rolling_feet": "yes"}, "rolling_feet"),
        (BaseEstimatorConfig, {"inekf": None}, "inekf"),
        (FootstepPlannerConfig, {"lookahead_steps_per_foot": 3.0}, "lookahead_steps_per_foot"),
        (RunSpec, {"controller": ["stand"]}, "controller"),
        (RunSpec, {"video": "yes"}, "video"),
        (PerceptionRunSpec, {"pose_oracle": "yes"}, "pose_oracle"),
        (PerceptionRunSpec, {"duration_s": float("nan")}, "duration_s"),
    ],
)
def test_wrong_types_and_non_finite_values_are_refused_naming_the_field(
    cls: type, kwargs: dict[str, Any], field: str
) -> None:
    with pytest.raises(ConfigError) as info:
        cls(**kwargs)
    assert re.match(rf"{field}[=\[]", str(info.value)), info.value
    assert isinstance(info.value, StepstoneError)


def test_lists_and_numpy_numbers_are_still_accepted() -> None:
    assert WorldConfig(spawn_xy_m=[0.1, -0.2]).spawn_xy_m == (0.1, -0.2)  # type: ignore[arg-type]
    hash(WorldConfig(spawn_xy_m=[0.1, -0.2]))  # type: ignore[arg-type]  # stored as a tuple
    assert RunConfig(duration_s=np.float64(2.0)).duration_s == 2.0
    assert type(TerrainConfig(seed=np.int64(4)).seed) is int  # type: ignore[arg-type]
    f32: Any = np.float32(2.0)
    assert type(RunConfig(duration_s=f32).duration_s) is float  # JSON-safe
    assert RunConfig(duration_s=2).duration_s == 2  # an int is a number of seconds


def test_the_shared_checks() -> None:
    assert check_real("x", 2, 0, 3) == 2.0
    assert check_int("n", np.int32(3), 0, 5) == 3
    assert check_vector("v", [1, 2], 2, -5, 5) == (1.0, 2.0)
    bad: object
    for bad in (True, "1", None, float("nan"), [1.0]):
        with pytest.raises(ConfigError, match="x="):
            check_real("x", bad)
    for bad in (1.5, True, "3"):
        with pytest.raises(ConfigError, match="n="):
            check_int("n", bad, 0, 5)
    for bad in ("ab", [1.0], [1.0, "a"], 3.0):
        with pytest.raises(ConfigError, match="v"):
            check_vector("v", bad, 2)


def test_numpy_is_pinned_to_a_release_whose_savez_takes_allow_pickle(tmp_path: Path) -> None:
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    (pin,) = [d for d in deps if re.match(r"numpy\b", d)]
    version = re.search(r">=\s*(\d+)\.(\d+)", pin)
    assert version and (int(version[1]), int(version[2])) >= (2, 2), pin
    assert "allow_pickle" in inspect.signature(np.savez_compressed).parameters
    TrialLog().save(tmp_path / "log.npz")
    assert set(load_log(tmp_path / "log.npz")) == set(LOG_FIELDS)  # no "allow_pickle" array
