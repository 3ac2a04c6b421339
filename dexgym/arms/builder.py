"""Turn an :class:`~dexgym.arms.model.ArmModel` with a hand on its flange into MuJoCo bodies (``MjSpec``).

The arm's chain goes through the hands' own builder (:func:`dexgym.hands.builder.add_chain`: one
body per DH row, link capsules, a site at the flange) and the hand is added by
:func:`dexgym.hands.builder.add_hand` with the flange body as its parent, so the simulated arm-hand
system and the numpy/CasADi kinematics of :mod:`dexgym.arms.kinematics` come from the same rows.

Names in the compiled model: ``arm_<j>`` (joints and bodies, ``j`` in the arm's joint names),
``arm_tip`` (site at the flange frame), ``arm_link<k>`` / ``arm_tip_geom`` (link capsules, flange
sphere), ``arm_base_geom`` (the pedestal), ``act_arm_<j>`` (actuators); then the hand's names
(:mod:`dexgym.hands.builder`). Actuator order: the arm's joints, then the hand's actuators.

Control modes (every actuator of the system, arm and hand alike):

* ``position`` -- PD servos on joint-angle targets (stiffness ``kp``, damping ratio ``dampratio``,
  torque-limited), as the hands' position mode;
* ``velocity`` -- joint-velocity commands: MuJoCo's *integrated-velocity* servo (``intvelocity``):
  the command is integrated into the servo's reference angle (an actuator activation, clamped to
  the joint range) and the same PD servo tracks that reference -- the velocity mode of a position-
  servoed robot such as the PA10, where a zero command holds the arm where it is against gravity;
* ``torque`` -- direct motor torques.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dexgym.arms.model import ArmModel
from dexgym.hands.builder import HAND_BIT, HAND_RGBA, OBJECT_BIT, HandNames, add_chain, add_hand
from dexgym.hands.model import HandModel

ARM_CONTROL_MODES = ("position", "velocity", "torque")
#: joint speed limit (rad/s) of the hand's servos in ``velocity`` mode: a finger closes its 80 deg
#: flexion in about half a second, as the DLR/HIT II's
HAND_VELOCITY_LIMIT_RAD_S = np.pi
ARM_RGBA = (0.92, 0.92, 0.90, 1.0)


@dataclass(frozen=True)
class ArmNames:
    """Names of the MuJoCo elements the builder created for an arm."""

    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    bodies: tuple[str, ...]
    flange_site: str
    geoms: tuple[str, ...]


def configure_servo(
    actuator: mujoco.MjsActuator,
    control: str,
    kp: float,
    dampratio: float,
    joint_range: tuple[float, float],
    torque_limit_nm: float,
    velocity_limit_rad_s: float,
) -> None:
    """Set a joint actuator to the ``position``, ``velocity`` (integrated) or ``torque`` mode."""
    lo, hi = joint_range
    if control == "position":
        actuator.set_to_position(kp=kp, dampratio=dampratio)
        actuator.ctrlrange = [lo, hi]
    elif control == "velocity":
        actuator.set_to_intvelocity(kp=kp, dampratio=dampratio)
        actuator.ctrlrange = [-velocity_limit_rad_s, velocity_limit_rad_s]
        actuator.actrange = [lo, hi]
        actuator.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
    elif control == "torque":
        actuator.set_to_motor()
        actuator.ctrlrange = [-torque_limit_nm, torque_limit_nm]
    else:
        raise ValueError(f"control={control!r} is not a control mode; expected one of {list(ARM_CONTROL_MODES)}")
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if control != "torque":
        actuator.forcerange = [-torque_limit_nm, torque_limit_nm]
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE


def add_arm_hand(
    spec: mujoco.MjSpec, arm: ArmModel, hand: HandModel, control: str = "position"
) -> tuple[ArmNames, HandNames]:
    """Add ``arm`` (base at the world origin) with ``hand`` fixed on its flange by ``arm.hand_mount``.

    Args:
        spec: the MjSpec to add to.
        arm: the arm description.
        hand: the hand description (joint-actuated: no tendons, no action transform).
        control: ``position``, ``velocity`` or ``torque`` for every actuator (see the module docstring).
    """
    if control not in ARM_CONTROL_MODES:
        raise ValueError(f"control={control!r} is not a control mode; expected one of {list(ARM_CONTROL_MODES)}")
    if hand.tendons or getattr(hand, "action_transform", None) is not None:
        raise ValueError(
            f"hand {hand.name!r} drives its joints through tendons or synergies; an arm carries a "
            "joint-actuated hand (dlr_hit2, four_finger)"
        )
    world = spec.worldbody
    base = arm.chain.base_matrix
    top = base @ np.array([0.0, 0.0, arm.base_height_m, 1.0])
    world.add_geom(
        name="arm_base_geom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[*base[:3, 3], *top[:3]],
        size=[arm.base_radius_m, 0, 0],
        contype=HAND_BIT,
        conaffinity=OBJECT_BIT,
        condim=3,
        rgba=ARM_RGBA,
        group=1,
    )
    geoms = ("arm_base_geom", *add_chain(world, arm.chain, arm.link_density_kg_m3))
    bodies = tuple(arm.joint_names)
    for name in bodies:
        body = spec.body(name)
        if arm.gravity_compensation:
            body.gravcomp = 1.0
    for g in geoms[1:]:
        spec.geom(g).rgba = ARM_RGBA
    # Actuators: the arm's first (the system's action order), then the hand's.
    act_names = []
    for act, (lo, hi), vmax in zip(arm.actuators, arm.joint_ranges, arm.velocity_limits, strict=True):
        a = spec.add_actuator(name=f"act_{act.joint}", target=act.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        configure_servo(a, control, act.kp_nm_per_rad, act.dampratio, (lo, hi), act.torque_limit_nm, vmax)
        act_names.append(a.name)
    flange = spec.body(arm.flange_body)
    palm_in_body = arm.tip_matrix @ arm.hand_mount_matrix
    hand_control = "torque" if control == "torque" else "position"
    hand_names = add_hand(
        spec, hand, hand_control, palm_pos_m=palm_in_body[:3, 3], palm_rot=palm_in_body[:3, :3], parent=flange
    )
    palm = spec.body(hand_names.palm_body)
    if arm.gravity_compensation:
        palm.gravcomp = 1.0  # the arm's controller carries its payload, the palm
    if control == "velocity":
        ranges = hand.actuated_ranges
        for act, name, rng in zip(hand.actuators, hand_names.actuators, ranges, strict=True):
            configure_servo(
                spec.actuator(name),
                "velocity",
                act.kp_nm_per_rad,
                act.dampratio,
                (float(rng[0]), float(rng[1])),
                act.torque_limit_nm,
                HAND_VELOCITY_LIMIT_RAD_S,
            )
    for k in range(len(hand.palm)):
        spec.geom(f"palm_geom{k}").rgba = HAND_RGBA
    names = ArmNames(
        joints=tuple(arm.joint_names),
        actuators=tuple(act_names),
        bodies=bodies,
        flange_site=f"{arm.chain.name}_tip",
        geoms=geoms,
    )
    return names, hand_names


def build_arm_hand_spec(
    arm: ArmModel, hand: HandModel, control: str = "position", timestep_s: float = 0.002, gravity: bool = False
) -> mujoco.MjSpec:
    """A spec holding only the arm and its hand (base at the origin; no gravity unless asked)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"{arm.name}_{hand.name}"
    spec.compiler.degree = False
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, -9.81] if gravity else [0.0, 0.0, 0.0]
    add_arm_hand(spec, arm, hand, control)
    return spec
