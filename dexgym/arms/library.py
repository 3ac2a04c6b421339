"""The shipped arms, described as :class:`~dexgym.arms.model.ArmModel` data.

``pa10`` -- Mitsubishi PA10-7C, 7 DoF (seed 003, section 9.2.1)
----------------------------------------------------------------
Seven revolute joints in the anthropomorphic S-R-S arrangement seed 003 describes ("two DoF at the
shoulder, two DoF at the elbow, and three DoF at the wrist"; names from the PA10 manual: S1, S2,
S3, E1, E2, W1, W2). **Source of the kinematics**: the PA10-7C's published Denavit-Hartenberg
parameters as tabulated by the manufacturer (Mitsubishi Heavy Industries, *PA10 portable general
purpose intelligent arm, operating manual*) and reproduced in the identification papers of the PA10
-- N. A. Bompos, P. K. Artemiadis, A. S. Oikonomopoulos, K. J. Kyriakopoulos, "Modeling, full
identification and control of the Mitsubishi PA-10 robot arm", IEEE/ASME AIM 2007 (the NTUA lab
of seed 003), and C. W. Kennedy, J. P. Desai, "Modeling and control of the Mitsubishi PA-10 robot
arm harmonic drive system", IEEE/ASME Trans. Mechatronics 10(3), 2005: all link offsets a = 0,
twists alternating -90 / +90 deg, and the four lengths

    base -> shoulder (S2 axis)  d1 = 0.317 m
    shoulder -> elbow (E1 axis) d3 = 0.450 m
    elbow -> wrist (W1 axis)    d5 = 0.480 m
    wrist -> flange             d7 = 0.070 m

(no internet here to re-read the manual: these are the values of those papers as we know them; a
public IK library, MAGIKS, lists 0.315 / 0.45 / 0.50 / 0.08 -- the same structure, within 2 cm).
Written here as modified DH rows ``(alpha_{i-1}, a_{i-1}, d_i)`` of :mod:`dexgym.hands.model`:
(0, 0, d1), (-90 deg, 0, 0), (+90 deg, 0, d3), (-90 deg, 0, 0), (+90 deg, 0, d5), (-90 deg, 0, 0),
(+90 deg, 0, d7); q = 0 is the arm stretched straight up, every joint offset zero.

Joint limits (manual): S1 +-177, S2 +-91, S3 +-174, E1 +-137, E2 +-255, W1 +-165, W2 +-255 deg.
Speed limits (manual): S1, S2 57 deg/s; S3, E1 114 deg/s; E2, W1, W2 360 deg/s -- the range of the
``velocity`` control mode.

Chosen here (not from a datasheet, and stated so): peak joint torques 232, 232, 100, 100, 29, 29,
29 N m (the order of the PA10's motor and harmonic-drive ratings; with the weight compensated they
are never approached in these tasks); position-servo stiffness 3000, 3000, 1500, 1500, 300, 300,
150 N m / rad, critically damped; reflected rotor inertias (armature) 0.5 .. 0.05 kg m^2 of
harmonic-drive joints; link capsules of 5.5 cm radius; the weight of the links and the palm
compensated by the controller (``gravity_compensation``).

The DLR/HIT II is mounted on the flange with its wrist z (the finger direction) along the flange
z and no other rotation: the palm frame *is* the flange frame (``hand_mount`` = identity).
"""

from __future__ import annotations

import numpy as np

from dexgym.arms.model import ArmModel
from dexgym.hands.model import ActuatorSpec, DHRow, FingerSpec, JointSpec

DEG = np.pi / 180.0

#: PA10-7C link lengths (m): base -> shoulder, shoulder -> elbow, elbow -> wrist, wrist -> flange
PA10_LENGTHS_M = (0.317, 0.450, 0.480, 0.070)
#: joint names of the PA10 manual
PA10_JOINTS = ("s1", "s2", "s3", "e1", "e2", "w1", "w2")
PA10_LIMITS_DEG = (177.0, 91.0, 174.0, 137.0, 255.0, 165.0, 255.0)
PA10_SPEED_DEG_S = (57.0, 57.0, 114.0, 114.0, 360.0, 360.0, 360.0)
PA10_TORQUE_NM = (232.0, 232.0, 100.0, 100.0, 29.0, 29.0, 29.0)
PA10_KP_NM_RAD = (3000.0, 3000.0, 1500.0, 1500.0, 300.0, 300.0, 150.0)
PA10_ARMATURE_KGM2 = (0.5, 0.5, 0.2, 0.2, 0.05, 0.05, 0.05)
PA10_DAMPING_NMS = (5.0, 5.0, 2.0, 2.0, 0.5, 0.5, 0.2)


def pa10(base_pose: np.ndarray | None = None, home_pose_rad: tuple[float, ...] | None = None) -> ArmModel:
    """The Mitsubishi PA10-7C (see the module docstring for the source of every number).

    Args:
        base_pose: 4x4 world <- arm base transform (default identity: standing upright at the origin).
        home_pose_rad: the resting posture (default: elbow bent, hand in front).
    """
    d1, d3, d5, d7 = PA10_LENGTHS_M
    rows = (
        DHRow(d_m=d1),
        DHRow(alpha_rad=-90 * DEG),
        DHRow(alpha_rad=90 * DEG, d_m=d3),
        DHRow(alpha_rad=-90 * DEG),
        DHRow(alpha_rad=90 * DEG, d_m=d5),
        DHRow(alpha_rad=-90 * DEG),
        DHRow(alpha_rad=90 * DEG, d_m=d7),
    )
    joints = tuple(
        JointSpec(
            name,
            row,
            (-lim * DEG, lim * DEG),
            damping_nms=damp,
            armature_kgm2=arm,
        )
        for name, row, lim, damp, arm in zip(
            PA10_JOINTS, rows, PA10_LIMITS_DEG, PA10_DAMPING_NMS, PA10_ARMATURE_KGM2, strict=True
        )
    )
    chain = FingerSpec(
        name="arm",
        base=tuple(tuple(float(x) for x in row) for row in (np.eye(4) if base_pose is None else base_pose)),
        joints=joints,
        tip=(),
        tip_radius_m=0.045,
        link_radius_m=0.055,
        pad=None,
    )
    actuators = tuple(
        ActuatorSpec(f"arm_{name}", torque, kp_nm_per_rad=kp)
        for name, torque, kp in zip(PA10_JOINTS, PA10_TORQUE_NM, PA10_KP_NM_RAD, strict=True)
    )
    # Elbow bent, hand held in front of the body above the table, palm facing left (the posture the
    # reach starts from: see dexgym.arms.workspace).
    home = (0.0, 35 * DEG, 0.0, 100 * DEG, 0.0, 45 * DEG, 0.0) if home_pose_rad is None else home_pose_rad
    return ArmModel(
        name="pa10",
        chain=chain,
        actuators=actuators,
        velocity_limits_rad_s=tuple(v * DEG for v in PA10_SPEED_DEG_S),
        hand_mount=tuple(tuple(float(x) for x in row) for row in np.eye(4)),
        home_pose_rad=tuple(float(x) for x in home),
        base_radius_m=0.08,
        base_height_m=0.26,
        description="Mitsubishi PA10-7C: 7 revolute joints (S-R-S), 0.317/0.45/0.48/0.07 m (seed 003, 9.2.1)",
    )


ARMS = {"pa10": pa10}


def make_arm(name: str, **kwargs) -> ArmModel:
    """Build a shipped arm by name (``pa10``)."""
    if name not in ARMS:
        raise ValueError(f"arm={name!r} is not a known arm; expected one of {sorted(ARMS)}")
    return ARMS[name](**kwargs)
