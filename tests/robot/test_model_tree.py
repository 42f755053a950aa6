"""The kinematic tree parsed from the compiled MuJoCo model, against hand-lumped URDF numbers."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.robot import a1
from stepstone.robot.model_tree import tree_from_mujoco
from tests.trajopt.mj_reference import robot_model


def _about_point(inertial: a1.Inertial, offset: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(m, h, I_o) of a URDF inertial whose link frame sits at ``offset`` (no rotation)."""
    ixx, iyy, izz, ixy, ixz, iyz = inertial.inertia
    i_com = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    c = np.asarray(inertial.com_m) + offset
    m = inertial.mass_kg
    return m, m * c, i_com + m * (c @ c * np.eye(3) - np.outer(c, c))


def test_tree_structure_and_total_mass() -> None:
    tree = tree_from_mujoco(robot_model())
    assert [b.name for b in tree.bodies[1:4]] == ["FR_hip", "FR_thigh", "FR_calf"]
    assert [b.parent for b in tree.bodies] == [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11]
    assert (tree.nq, tree.nv) == (19, 18)
    assert tree.total_mass_kg == pytest.approx(a1.total_mass_kg(), abs=1e-12)
    k, r = tree.sites["RL_foot"]
    assert tree.bodies[k].name == "RL_calf"
    np.testing.assert_allclose(r, [0.0, 0.0, -a1.CALF_LENGTH_M], atol=1e-15)


@pytest.mark.parametrize("leg", range(4))
def test_welded_bodies_lumped_with_parallel_axis(leg: int) -> None:
    """Calf + foot, hip + shoulder, trunk + imu, from the a1 constants by hand."""
    tree = tree_from_mujoco(robot_model())
    name = a1.LEG_NAMES[leg]
    by_name = {b.name: b for b in tree.bodies}
    side = a1.LEG_SIDE_SIGN[leg]
    cases = {
        f"{name}_calf": [(a1.CALF, np.zeros(3)), (a1.FOOT, np.array([0, 0, -a1.CALF_LENGTH_M]))],
        f"{name}_hip": [
            (a1.hip_inertial(leg), np.zeros(3)),
            (a1.SHOULDER_LINK, np.array([0, side * a1.SHOULDER_OFFSET_Y_M, 0])),
        ],
        "trunk": [(a1.TRUNK, np.zeros(3)), (a1.IMU_LINK, np.zeros(3))],
    }
    for body_name, parts in cases.items():
        m, h, i_o = (sum(x) for x in zip(*(_about_point(p, o) for p, o in parts), strict=True))
        body = by_name[body_name]
        assert body.mass_kg == pytest.approx(m, abs=1e-12)
        np.testing.assert_allclose(body.first_moment_kgm, h, atol=1e-12)
        np.testing.assert_allclose(body.inertia_origin_kgm2, i_o, atol=1e-10)


def test_rejects_models_it_cannot_represent() -> None:
    no_free = "<mujoco><worldbody><body name='trunk'><joint type='hinge'/><geom size='0.1'/>"
    no_free += "</body></worldbody></mujoco>"
    with pytest.raises(ConfigError, match="free joint"):
        tree_from_mujoco(mujoco.MjModel.from_xml_string(no_free))
    ball = "<mujoco><worldbody><body name='trunk'><freejoint/><geom size='0.1'/><body pos='0 0 1'>"
    ball += "<joint type='ball'/><geom size='0.1'/></body></body></worldbody></mujoco>"
    with pytest.raises(ConfigError, match="one hinge"):
        tree_from_mujoco(mujoco.MjModel.from_xml_string(ball))
    with pytest.raises(ConfigError, match="no body 'torso'"):
        tree_from_mujoco(robot_model(), base_body="torso")
