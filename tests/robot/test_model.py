"""The A1 MJCF against Unitree's URDF numbers.

Reference numbers are written out here, copied by hand from Unitree's public A1
URDF (``a1_description``, file ``pybullet_data/a1/a1.urdf`` in the pybullet 3.2.7
wheel), so that a typo in ``stepstone.robot.a1`` cannot also be in the test.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.robot import a1, mjcf

URDF_LINK_MASS_KG = {
    "trunk": 4.713,
    "imu_link": 0.001,
    "hip": 0.696,
    "shoulder": 0.001,  # "{leg}_upper_shoulder", collision-only link
    "thigh": 1.013,  # "{leg}_upper"
    "calf": 0.166,  # "{leg}_lower"
    "foot": 0.06,  # "{leg}_toe"
}
URDF_TOTAL_MASS_KG = 4.713 + 0.001 + 4 * (0.696 + 0.001 + 1.013 + 0.166 + 0.06)
URDF_HIP_XYZ = {"FR": (0.183, -0.047, 0.0), "FL": (0.183, 0.047, 0.0)}
URDF_HIP_XYZ |= {"RR": (-0.183, -0.047, 0.0), "RL": (-0.183, 0.047, 0.0)}
URDF_THIGH_XYZ = {"FR": (0, -0.08505, 0), "FL": (0, 0.08505, 0)}
URDF_THIGH_XYZ |= {"RR": (0, -0.08505, 0), "RL": (0, 0.08505, 0)}
URDF_CALF_XYZ = (0.0, 0.0, -0.2)
URDF_TOE_XYZ = (0.0, 0.0, -0.2)
URDF_RANGES = {
    "hip": (-0.802851455917, 0.802851455917),
    "thigh": (-1.0471975512, 4.18879020479),
    "calf": (-2.69653369433, -0.916297857297),
}
# (ixx, iyy, izz, ixy, ixz, iyz) and CoM of two mirrored links, straight from the URDF.
URDF_RL_HIP = (
    (0.003311, 0.000635, 3.1e-05),
    (0.000469246, 0.00080749, 0.000552929, 9.409e-06, 3.42e-07, -4.66e-07),
)
URDF_FL_THIGH = (
    (-0.003237, -0.022327, -0.027326),
    (0.005529065, 0.005139339, 0.001367788, 4.825e-06, 0.000343869, 2.2448e-05),
)
URDF_TRUNK = (
    (0.012731, 0.002186, 0.000515),
    (0.01683993, 0.056579028, 0.064713601, 8.3902e-05, 0.000597679, 2.5134e-05),
)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(mjcf.robot_xml())


def _full_inertia(
    ixx: float, iyy: float, izz: float, ixy: float, ixz: float, iyz: float
) -> np.ndarray:
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _body_inertia_in_body_frame(model: mujoco.MjModel, name: str) -> tuple[np.ndarray, np.ndarray]:
    b = model.body(name)
    flat = np.zeros(9)
    mujoco.mju_quat2Mat(flat, b.iquat)
    R = flat.reshape(3, 3)
    return np.asarray(b.ipos), R @ np.diag(b.inertia) @ R.T


def test_total_mass_matches_urdf(model: mujoco.MjModel) -> None:
    assert float(np.sum(model.body_mass)) == pytest.approx(URDF_TOTAL_MASS_KG, abs=1e-12)
    assert a1.total_mass_kg() == pytest.approx(URDF_TOTAL_MASS_KG, abs=1e-12)


@pytest.mark.parametrize("leg", a1.LEG_NAMES)
@pytest.mark.parametrize("part", ["hip", "shoulder", "thigh", "calf", "foot"])
def test_link_masses_match_urdf(model: mujoco.MjModel, leg: str, part: str) -> None:
    assert model.body(f"{leg}_{part}").mass[0] == pytest.approx(URDF_LINK_MASS_KG[part])


def test_trunk_mass(model: mujoco.MjModel) -> None:
    assert model.body("trunk").mass[0] == pytest.approx(URDF_LINK_MASS_KG["trunk"])
    assert model.body("imu_link").mass[0] == pytest.approx(URDF_LINK_MASS_KG["imu_link"])


@pytest.mark.parametrize(
    ("body", "ref"), [("RL_hip", URDF_RL_HIP), ("FL_thigh", URDF_FL_THIGH), ("trunk", URDF_TRUNK)]
)
def test_inertias_and_com_match_urdf(model: mujoco.MjModel, body: str, ref: tuple) -> None:
    com, inertia = _body_inertia_in_body_frame(model, body)
    np.testing.assert_allclose(com, ref[0], atol=1e-12)
    np.testing.assert_allclose(inertia, _full_inertia(*ref[1]), atol=1e-10)


@pytest.mark.parametrize("leg", a1.LEG_NAMES)
def test_joint_origins_and_link_lengths(model: mujoco.MjModel, leg: str) -> None:
    np.testing.assert_allclose(model.body(f"{leg}_hip").pos, URDF_HIP_XYZ[leg], atol=1e-12)
    np.testing.assert_allclose(model.body(f"{leg}_thigh").pos, URDF_THIGH_XYZ[leg], atol=1e-12)
    np.testing.assert_allclose(model.body(f"{leg}_calf").pos, URDF_CALF_XYZ, atol=1e-12)
    np.testing.assert_allclose(model.body(f"{leg}_foot").pos, URDF_TOE_XYZ, atol=1e-12)
    assert a1.THIGH_LENGTH_M == 0.2 and a1.CALF_LENGTH_M == 0.2


@pytest.mark.parametrize("leg", a1.LEG_NAMES)
def test_joint_axes_and_ranges(model: mujoco.MjModel, leg: str) -> None:
    axes = {"hip": (1, 0, 0), "thigh": (0, 1, 0), "calf": (0, 1, 0)}
    for part, axis in axes.items():
        joint = model.joint(f"{leg}_{part}")
        np.testing.assert_allclose(joint.axis, axis)
        np.testing.assert_allclose(joint.range, URDF_RANGES[part], atol=1e-9)
        assert joint.damping[0] > 0 and model.dof_armature[joint.dofadr[0]] > 0


def test_motors_are_torque_limited(model: mujoco.MjModel) -> None:
    assert model.nu == 12
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-33.5, 33.5]] * 12)
    assert np.all(model.actuator_ctrllimited)
    for i, name in enumerate(a1.JOINT_NAMES):
        assert model.joint(int(model.actuator_trnid[i, 0])).name == name


def test_feet_are_spheres_of_two_centimetres(model: mujoco.MjModel) -> None:
    for leg in a1.LEG_NAMES:
        geom = model.geom(f"{leg}_foot")
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert geom.size[0] == pytest.approx(0.02)


def test_sensors_exist(model: mujoco.MjModel) -> None:
    names = {model.sensor(i).name for i in range(model.nsensor)}
    assert {"gyro", "accelerometer"} <= names
    assert {f"{leg}_touch" for leg in a1.LEG_NAMES} <= names


def test_depth_camera_sees_ground_from_about_0p3_to_1p5_m_ahead() -> None:
    # Flat plane at z=0, trunk at the nominal height: cast rays through the centre
    # column of the image's top and bottom rows and find where they meet the ground.
    xml = mjcf.robot_xml(extra_worldbody='<geom name="g" type="plane" size="20 20 0.1"/>')
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[2] = a1.NOMINAL_STANDING_HEIGHT_M
    d.qpos[7:] = a1.NOMINAL_JOINT_ANGLES_RAD
    mujoco.mj_forward(m, d)
    cam = m.camera("depth_camera")
    assert cam.fovy[0] == pytest.approx(58.0)
    R = d.cam_xmat[cam.id].reshape(3, 3)
    pos = d.cam_xpos[cam.id]
    half = np.deg2rad(cam.fovy[0] / 2)
    hits = []
    for tilt in (-half, +half):  # bottom and top image edge
        direction_cam = np.array([0.0, np.sin(tilt), -np.cos(tilt)])
        direction = R @ direction_cam
        geomid = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(m, d, pos, direction, None, 1, -1, geomid)
        assert geomid[0] == m.geom("g").id
        hits.append(pos[0] + dist * direction[0])
    near_x, far_x = hits
    # "about 0.3 m to 1.5 m ahead": 58 deg cannot span exactly that from this height.
    assert 0.25 <= near_x <= 0.35 and 1.5 <= far_x <= 1.8
