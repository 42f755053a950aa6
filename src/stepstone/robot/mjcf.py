"""The project's own MJCF of the Unitree A1, generated from :mod:`stepstone.robot.a1`.

Collision geometry is primitive: a box trunk, cylinder hips, capsule thigh and calf
links, sphere feet.  Each of the 12 joints has a torque motor limited to
``MOTOR_TORQUE_LIMIT_NM``.  Sensors: an IMU site (gyro + accelerometer), one touch
sensor per foot, joint position and velocity sensors, and a forward-facing depth
camera ``depth_camera`` on a bracket at the front of the trunk, pitched down 44 deg so
that its RealSense-D435-like field of view (58 deg vertical, ~89 deg horizontal at
424x240) sees the ground from about 0.31 m to 1.56 m ahead of the trunk centre, with
the robot's own hips out of view.

Names used by the rest of the stack: body ``trunk``; bodies ``{leg}_hip``,
``{leg}_thigh``, ``{leg}_calf``, ``{leg}_foot``; joints ``{leg}_{hip|thigh|calf}``;
geoms ``trunk_collision``, ``{leg}_thigh_collision``, ``{leg}_foot``; sites ``imu``
and ``{leg}_foot``; sensors ``gyro``, ``accelerometer``, ``{leg}_touch``.
"""

from __future__ import annotations

import numpy as np

from stepstone.robot import a1

# On a bracket at the front of the trunk, above and ahead of the front hips, so that the
# hips stay out of the view (at x = 0.15, z = 0.03 they filled 2/3 of the image).
CAMERA_POS_BODY_M = (0.20, 0.0, 0.10)
CAMERA_PITCH_DOWN_RAD = np.deg2rad(44.0)
CAMERA_FOVY_DEG = 58.0
THIGH_CAPSULE_RADIUS_M = 0.016
CALF_CAPSULE_RADIUS_M = 0.009
# Foot friction is the allowed minimum: MuJoCo takes the larger coefficient of a
# contact pair, so the terrain's friction is the one that acts.
FOOT_FRICTION = "0.05 0.005 0.0001"


def _v(x: tuple[float, ...] | np.ndarray) -> str:
    return " ".join(f"{float(c):.9g}" for c in x)


def _inertial(inertial: a1.Inertial) -> str:
    return (
        f'<inertial pos="{_v(inertial.com_m)}" mass="{inertial.mass_kg:.9g}" '
        f'fullinertia="{_v(inertial.inertia)}"/>'
    )


def _leg_xml(leg: int) -> str:
    name = a1.LEG_NAMES[leg]
    side = a1.LEG_SIDE_SIGN[leg]
    hip_pos = a1.hip_position_body(leg)
    thigh_y = side * a1.THIGH_OFFSET_Y_M
    shoulder_y = side * a1.SHOULDER_OFFSET_Y_M
    (h_lo, h_hi), (t_lo, t_hi), (c_lo, c_hi) = (
        a1.HIP_RANGE_RAD,
        a1.THIGH_RANGE_RAD,
        a1.CALF_RANGE_RAD,
    )
    lt, lc = a1.THIGH_LENGTH_M, a1.CALF_LENGTH_M
    return f"""
    <body name="{name}_hip" pos="{_v(hip_pos)}">
      {_inertial(a1.hip_inertial(leg))}
      <joint name="{name}_hip" axis="1 0 0" range="{h_lo:.9g} {h_hi:.9g}"/>
      <geom name="{name}_hip_collision" type="cylinder" size="0.046 0.02" quat="0.70710678 0.70710678 0 0"/>
      <body name="{name}_shoulder" pos="0 {shoulder_y:.9g} 0">
        {_inertial(a1.SHOULDER_LINK)}
        <geom name="{name}_shoulder_collision" type="cylinder" size="0.041 0.016" quat="0.70710678 0.70710678 0 0"/>
      </body>
      <body name="{name}_thigh" pos="0 {thigh_y:.9g} 0">
        {_inertial(a1.thigh_inertial(leg))}
        <joint name="{name}_thigh" axis="0 1 0" range="{t_lo:.9g} {t_hi:.9g}"/>
        <geom name="{name}_thigh_collision" type="capsule" size="{THIGH_CAPSULE_RADIUS_M}" fromto="0 0 0 0 0 {-lt:.9g}"/>
        <body name="{name}_calf" pos="0 0 {-lt:.9g}">
          {_inertial(a1.CALF)}
          <joint name="{name}_calf" axis="0 1 0" range="{c_lo:.9g} {c_hi:.9g}"/>
          <geom name="{name}_calf_collision" type="capsule" size="{CALF_CAPSULE_RADIUS_M}" fromto="0 0 0 0 0 {-(lc - a1.FOOT_RADIUS_M):.9g}"/>
          <body name="{name}_foot" pos="0 0 {-lc:.9g}">
            {_inertial(a1.FOOT)}
            <geom name="{name}_foot" type="sphere" size="{a1.FOOT_RADIUS_M}" friction="{FOOT_FRICTION}" rgba="0.2 0.2 0.2 1"/>
            <site name="{name}_foot" size="{a1.FOOT_RADIUS_M + 0.004:.4g}" rgba="0 0 0 0"/>
          </body>
        </body>
      </body>
    </body>"""


def _camera_xml() -> str:
    # A MuJoCo camera looks along its -z axis with +y up in the image.  Image x is
    # body -y; "up" is body +z tilted forward by the pitch.
    c, s = np.cos(CAMERA_PITCH_DOWN_RAD), np.sin(CAMERA_PITCH_DOWN_RAD)
    return (
        f'<camera name="depth_camera" pos="{_v(CAMERA_POS_BODY_M)}" '
        f'xyaxes="0 -1 0 {s:.9g} 0 {c:.9g}" fovy="{CAMERA_FOVY_DEG}"/>'
    )


def robot_body_xml(base_pos_world: tuple[float, float, float] = (0.0, 0.0, 0.3)) -> str:
    """The ``<body name="trunk">`` element (free joint, trunk, four legs, camera, IMU)."""
    legs = "".join(_leg_xml(i) for i in range(a1.N_LEGS))
    half = _v(np.asarray(a1.TRUNK_BOX_SIZE_M) / 2.0)
    return f"""
  <body name="trunk" pos="{_v(base_pos_world)}" childclass="a1">
    <freejoint name="base"/>
    {_inertial(a1.TRUNK)}
    <geom name="trunk_collision" type="box" size="{half}" rgba="0.75 0.75 0.78 1"/>
    <body name="imu_link">
      {_inertial(a1.IMU_LINK)}
      <site name="imu" size="0.01" rgba="1 0 0 0.5"/>
    </body>
    {_camera_xml()}
    {legs}
  </body>"""


def robot_default_xml() -> str:
    """``<default class="a1">``: joint damping/armature and collision bits of the robot."""
    return f"""
  <default class="a1">
    <joint damping="{a1.JOINT_DAMPING_NMS}" armature="{a1.JOINT_ARMATURE_KGM2}" limited="true"/>
    <geom contype="1" conaffinity="1" rgba="0.35 0.35 0.4 1"/>
    <motor ctrlrange="{-a1.MOTOR_TORQUE_LIMIT_NM} {a1.MOTOR_TORQUE_LIMIT_NM}" ctrllimited="true"/>
  </default>"""


def robot_actuator_xml() -> str:
    """One torque motor per joint, in :data:`stepstone.robot.a1.JOINT_NAMES` order."""
    motors = "\n    ".join(
        f'<motor name="{j}_motor" class="a1" joint="{j}" gear="1"/>' for j in a1.JOINT_NAMES
    )
    return f"<actuator>\n    {motors}\n  </actuator>"


def robot_sensor_xml() -> str:
    """IMU, foot touch, joint position and velocity sensors (names in module docstring)."""
    touch = "".join(f'\n    <touch name="{n}_touch" site="{n}_foot"/>' for n in a1.LEG_NAMES)
    jpos = "".join(f'\n    <jointpos name="{j}_pos" joint="{j}"/>' for j in a1.JOINT_NAMES)
    jvel = "".join(f'\n    <jointvel name="{j}_vel" joint="{j}"/>' for j in a1.JOINT_NAMES)
    return f"""<sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>{touch}{jpos}{jvel}
  </sensor>"""


def robot_xml(timestep_s: float = 0.001, extra_worldbody: str = "") -> str:
    """A complete MJCF document: the A1 and whatever ``extra_worldbody`` adds (e.g. terrain)."""
    return f"""<mujoco model="stepstone_a1">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep_s:.9g}" integrator="implicitfast"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <map znear="0.01" zfar="50"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.1 0.1 0.15"
      width="256" height="256"/>
  </asset>
  <default>{robot_default_xml()}
  </default>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    {extra_worldbody}
    {robot_body_xml()}
  </worldbody>
  {robot_actuator_xml()}
  {robot_sensor_xml()}
</mujoco>
"""
