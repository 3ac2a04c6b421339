"""A pre-grasp the Grasp and HoldForce tasks start from: the robust grasp of seed 003, backed off the object.

:func:`robust_pregrasp` runs the grasp synthesis (:mod:`dexgym.grasp.synthesis`, eqs. 9.10-9.18) for a hand, an
object and the gravity directions a task holds it under, and turns the chosen grasp into a start:

* ``theta_contact``: the synthesised posture (every fingertip on its planned contact);
* ``theta_pregrasp``: each finger backed off from it along the hand's closing direction until its fingertip
  clears the object by ``clearance_m`` (as far as the joint limits allow: a finger that cannot back off starts
  at its contact posture);
* ``theta_close``: the closing direction carried on through the contact (``overshoot`` times the back-off, at
  least ``min_overshoot_rad``, within the joint limits), so a closing expert's path crosses the planned contact
  early (closing experts advance a fixed share of their path a step: a long path closes as fast as the hand's own);
* ``object_pos_palm``, ``object_yaw_rad``: where the object's centre goes in the palm frame, and its yaw about the
  world vertical (the box's; 0 for the round objects).

:func:`robust_hand` packs it into a :class:`~dexgym.hands.model.HandModel` whose open and closing poses are that
path and whose object offset is that placement, so the tasks' own start (the support, the noise on the object's
pose, HoldForce's settle) and every closing expert use the robust grasp unchanged. Results are kept per
(hand, object, gravity set, options) for the process: a synthesis costs seconds (``benchmarks/robust_grasp.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dexgym.grasp.synthesis import GraspSynthesis, SynthesisOptions, SynthesizedGrasp, gravity_task
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec

DEG = np.pi / 180.0


@dataclass(frozen=True)
class RobustPregrasp:
    """A start from the robust grasp (module docstring); angles in actuated coordinates (rad), palm frame (m)."""

    theta_contact: np.ndarray
    theta_pregrasp: np.ndarray
    theta_close: np.ndarray
    object_pos_palm: np.ndarray
    object_yaw_rad: float
    synthesis: SynthesizedGrasp


_CACHE: dict[tuple, RobustPregrasp] = {}


def _key(hand: HandModel, obj: ObjectSpec, gravity: np.ndarray, options: SynthesisOptions, extra: tuple) -> tuple:
    return (
        hand.name,
        tuple(np.round(hand.open_pose, 9)),
        tuple(np.round(hand.close_pose, 9)),
        tuple(np.round(np.asarray(hand.grasp_centre_m) + np.asarray(hand.object_offset_m(obj.name)), 9)),
        obj,
        tuple(np.round(np.asarray(gravity, dtype=float).ravel(), 9)),
        repr(options),
        extra,
    )


def robust_pregrasp(
    hand: HandModel,
    obj: ObjectSpec,
    gravity_obj: np.ndarray,
    options: SynthesisOptions | None = None,
    clearance_m: float = 0.003,
    overshoot: float = 1.5,
    min_overshoot_rad: float = 60.0 * DEG,
) -> RobustPregrasp:
    """The robust grasp of ``obj`` in ``hand`` for the gravity vectors ``gravity_obj`` (k, 3; object frame = world
    axes, the object upright), as a start (module docstring). Cached per process."""
    options = options or SynthesisOptions()
    key = _key(hand, obj, gravity_obj, options, (clearance_m, overshoot, min_overshoot_rad))
    if key in _CACHE:
        return _CACHE[key]
    syn = GraspSynthesis(hand, obj, gravity_task(obj, gravity_obj), options=options)
    result = syn.solve()
    grasp = result.grasp
    theta = grasp.theta
    pos = grasp.object_pos_palm
    rot = syn.rot_palm_object(grasp.object_yaw_rad)
    pinv = np.linalg.pinv(syn.C)
    direction = pinv @ hand.close_pose - pinv @ hand.open_pose  # the hand's closing direction
    lo, hi = hand.actuated_ranges[:, 0], hand.actuated_ranges[:, 1]
    pre, close = theta.copy(), theta.copy()
    for i, finger in enumerate(hand.fingers):
        cols = syn.act_finger == i
        d = direction[cols] / max(float(np.linalg.norm(direction[cols])), 1e-12)
        back = 0.0
        for step in np.linspace(0.0, 60.0 * DEG, 121)[1:]:
            th = theta.copy()
            th[cols] = np.clip(theta[cols] - step * d, lo[cols], hi[cols])
            if np.allclose(th[cols], pre[cols]):  # at the limits: no further back
                break
            pre[cols] = th[cols]
            back = step
            tip = syn.kin.fingertip_positions(syn.C @ th)[i]
            gap = syn.obj.surface_distance((tip - pos) @ rot)[0] - finger.tip_radius_m
            if gap >= clearance_m:
                break
        ahead = max(overshoot * back, min_overshoot_rad)
        close[cols] = np.clip(theta[cols] + ahead * d, lo[cols], hi[cols])
    out = RobustPregrasp(theta.copy(), pre, close, pos.copy(), float(grasp.object_yaw_rad), result)
    _CACHE[key] = out
    return out


def robust_hand(hand: HandModel, obj: ObjectSpec, start: RobustPregrasp) -> HandModel:
    """``hand`` with its open pose at the pre-grasp, its closing pose through the contact, and ``obj`` placed at
    the robust grasp's position (per-object preshape offsets are replaced by the synthesised posture; the yaw,
    ``start.object_yaw_rad``, is the task's to apply)."""
    names = [a.joint for a in hand.actuators]
    open_pose = dict(zip(names, (float(v) for v in start.theta_pregrasp), strict=True))
    close_pose = dict(zip(names, (float(v) for v in start.theta_close), strict=True))
    offset = np.asarray(start.object_pos_palm) - np.asarray(hand.grasp_centre_m)
    offsets = dict(hand.grasp_object_offsets_m) | {obj.name: tuple(float(v) for v in offset)}
    return replace(
        hand,
        open_pose_rad=open_pose,
        close_pose_rad=close_pose,
        grasp_object_offsets_m=offsets,
        grasp_preshape_offsets_rad={},
    )
