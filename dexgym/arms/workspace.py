"""The reach-to-grasp workspace: where the arm, the table, the objects and the grasps are.

One :class:`ReachGraspLayout` is shared by the environment (:mod:`dexgym.envs.reach_grasp`), the
demonstrations (:mod:`dexgym.planner.demonstrations`) and the experts, so the scene that is
simulated and the one that is planned in are the same.

World frame: origin on the table top below the arm's shoulder, x forward (away from the robot),
y to the left, z up.

* **The arm** hangs from above like a person's arm from the shoulder: the PA10's base is mounted
  upside down (its S1 axis vertical, pointing down) with the shoulder (S2 axis) ``shoulder_height_m``
  = 0.60 m above the table -- a seated person's shoulder for the PA10's 1.6x human segment lengths --
  and turned ``base_yaw_rad`` about the vertical so that S1 is near the middle of its range over the
  workspace. Upright, the PA10's S2 (+-91 deg) could never bring the elbow below the shoulder, so no
  human-like posture would exist.
* **The table** top is z = 0; it starts 0.2 m in front of the shoulder.
* **Objects** stand on a thin *stand* (a post of 2 cm radius; a three-point tee for the sphere) that
  brings the grasp centre ``grasp_height_m`` = 0.12 m above the table: the side grasp's lowest finger
  is 6 cm below it and would otherwise strike the table (objects on a shelf, as seed 003's bookcase).
  An object's position is drawn uniformly in the ``region`` (x 0.50-0.70 m, y -0.15-0.15 m: the
  demonstrations' region, ``DEMO_REGION``), its yaw uniformly in [-pi, pi).
* **The grasp** is the Grasp-v0 side grasp of the hand (the object at the hand's grasp centre plus its
  per-object offset, the object's axis along the palm's y axis), turned so that the thumb is up and
  the palm faces the object from the right (:meth:`ReachGraspLayout.palm_rotation`), with the fingers
  pointing ``approach_yaw_offset_rad`` = 30 deg left of the shoulder-object bearing; a box's grasp
  yaw is the nearest one that faces its sides. The hand reaches it moving along its fingers (the open
  hand is a "C" open towards its fingertips, thumb and fingers 1 cm clear of the object's sides): a
  reach ends at the *pre-grasp*, ``approach_m`` = 10 cm back along the fingers, and the approach from
  there is a straight line along them.
* **The start**: the arm at ``home_arm_rad`` -- the palm 0.25 m above the table at the right, fingers
  forward, the elbow out (found with the anthropomorphic mapping of
  :mod:`dexgym.planner.anthropomorphic`; ``tests/test_arm.py`` re-derives it) -- and the hand relaxed
  (a quarter along its closing path).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dexgym.arguments import ArgumentError, Vector, fail
from dexgym.arms.library import PA10_LENGTHS_M, pa10
from dexgym.arms.model import ArmModel
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec
from dexgym.transforms import rot_x, rot_z

DEG = np.pi / 180.0

#: (x_lo, x_hi, y_lo, y_hi) of the demonstrations' object positions (m): the default region
DEMO_REGION = (0.50, 0.70, -0.15, 0.15)
#: a wider region for generalisation tests: positions in it but outside DEMO_REGION are "outside"
OUTER_REGION = (0.42, 0.78, -0.24, 0.24)


def region_contains(region: tuple[float, float, float, float], xy: np.ndarray) -> bool:
    """Whether the point ``xy`` (m) lies in the box ``region`` = (x_lo, x_hi, y_lo, y_hi)."""
    x, y = float(xy[0]), float(xy[1])
    return region[0] <= x <= region[1] and region[2] <= y <= region[3]


def check_region(region: tuple[float, ...], name: str = "workspace") -> tuple[float, float, float, float]:
    """Validate an (x_lo, x_hi, y_lo, y_hi) box (m) on the table and within the outer region's reach.

    Four finite numbers (a list, tuple or 1-D array; no bools), lo <= hi, inside :data:`OUTER_REGION`: an
    :class:`~dexgym.arguments.ArgumentError` naming ``name`` otherwise (a wrong type also a ``TypeError``).
    """
    expected = f"(x_lo, x_hi, y_lo, y_hi) in metres with lo <= hi, a box inside {OUTER_REGION}"
    try:
        r = tuple(float(v) for v in Vector(4).check(name, region))
    except ArgumentError as e:  # the same refusal, saying what a region is
        fail(name, region, expected, type_error=isinstance(e, TypeError))
    if not (r[0] <= r[1] and r[2] <= r[3]):
        fail(name, region, expected)
    lo = OUTER_REGION
    if r[0] < lo[0] - 1e-9 or r[1] > lo[1] + 1e-9 or r[2] < lo[2] - 1e-9 or r[3] > lo[3] + 1e-9:
        fail(name, region, f"a box inside the reachable table area {lo} (x_lo, x_hi, y_lo, y_hi; m, lo <= hi)")
    return r  # type: ignore[return-value]


@dataclass(frozen=True)
class ReachGraspLayout:
    """Geometry of the reach-to-grasp scene (see the module docstring). Lengths in m, angles in rad."""

    shoulder_height_m: float = 0.60
    base_yaw_rad: float = -110 * DEG
    table_x_m: tuple[float, float] = (0.20, 1.00)
    table_y_m: tuple[float, float] = (-0.60, 0.60)
    table_thickness_m: float = 0.04
    grasp_height_m: float = 0.12
    stand_radius_m: float = 0.02
    #: the grasp centre's height above the object's centre, per object (m): tall objects are held
    #: above their middle, so the lowest finger clears the stand
    grasp_above_centre_m: dict[str, float] = field(
        default_factory=lambda: {"cylinder": 0.02, "bottle": 0.02, "box": 0.0, "sphere": -0.015}
    )
    approach_yaw_offset_rad: float = 30 * DEG
    #: where the object sits in the hand for this approach (palm frame, m, added to the hand's own
    #: per-object offset): the sphere and the box towards the thumb (-x) and the fingertips (+z), so
    #: that the open hand slides on along its fingers with 6-8 mm to spare (the fixed-hand offsets leave
    #: the sphere overlapping the middle fingertip by 4 mm, the box 0.9 mm clear); the cylinder 2.5 mm
    #: (2.7 mm clear; moved as far as the box, the thumb strikes the tall cylinder first and topples it
    #: off its stand: linear-reach expert 2/12 vs 12/12 at 2.5 mm), the bottle stays (2.8 mm clear)
    reach_object_offsets_m: dict[str, tuple[float, float, float]] = field(
        default_factory=lambda: {
            "cylinder": (-0.0025, 0.0, 0.0),
            "bottle": (0.0, 0.0, 0.0),
            "sphere": (-0.01, 0.0, 0.005),
            "box": (-0.0075, 0.0, 0.005),
        }
    )
    #: the pre-grasp: the grasp pose this far back along the fingers (m); the last stretch of a reach
    #: is the approach from it, along the fingers
    approach_m: float = 0.10
    #: turn the hand half a turn about its fingers from its own mount (thumb up, palm to the right of
    #: the object) -- False keeps the hand's mount (thumb down, palm to the left), as in Grasp-v0
    thumb_up: bool = True
    #: the arm's start posture (rad): palm at (0.25, -0.30, 0.25) m, fingers 10 deg left of forward,
    #: thumb up, elbow 60 deg out from its lowest point
    home_arm_rad: tuple[float, ...] = (0.6236, 0.8534, 0.9702, -2.0010, -0.6545, -0.4452, -0.2651)
    home_palm_m: tuple[float, float, float] = (0.25, -0.30, 0.25)
    home_palm_yaw_rad: float = 10 * DEG
    #: the human elbow's swivel (rad) out from its lowest point, and the side "out" is
    elbow_swivel_rad: float = 60 * DEG
    elbow_lateral: tuple[float, float, float] = (0.0, -1.0, 0.0)
    #: half-width (rad) of the uniform noise on the arm's start joints (the episodes' and the demonstrations')
    start_noise_rad: float = 0.05
    #: the hand's start: this far along its closing path (open pose -> closed pose), a relaxed hand
    hand_rest_closure: float = 0.25

    # ------------------------------------------------------------------ the arm
    def base_pose(self) -> np.ndarray:
        """4x4 world <- arm base: upside down, shoulder at ``shoulder_height_m``, turned ``base_yaw_rad``."""
        t = np.eye(4)
        t[:3, :3] = rot_z(self.base_yaw_rad) @ rot_x(np.pi)
        t[:3, 3] = [0.0, 0.0, self.shoulder_height_m + PA10_LENGTHS_M[0]]
        return t

    def make_arm(self) -> ArmModel:
        """The PA10-7C mounted in this layout, with its home posture."""
        return pa10(base_pose=self.base_pose(), home_pose_rad=self.home_arm_rad)

    @property
    def shoulder_m(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.shoulder_height_m])

    @property
    def segment_lengths_m(self) -> tuple[float, float]:
        """(upper arm, forearm) of the arm: shoulder -> elbow, elbow -> wrist centre (m)."""
        return PA10_LENGTHS_M[1], PA10_LENGTHS_M[2]

    # ------------------------------------------------------------------ objects
    def object_centre_height(self, obj: ObjectSpec) -> float:
        """Height (m) of an upright object's centre on its stand."""
        return self.grasp_height_m - self.grasp_above_centre_m.get(obj.shape, 0.0)

    def stand_top_height(self, obj: ObjectSpec) -> float:
        """Height (m) of the stand's top: where the object's base (a sphere's tee) sits."""
        if obj.shape == "sphere":
            r_ball, r_tee = 0.006, 0.6 * self.stand_radius_m + 0.006
            drop = np.sqrt((obj.size_m[0] + r_ball) ** 2 - r_tee**2)
            return self.object_centre_height(obj) - drop
        return self.object_centre_height(obj) - obj.half_height_m

    # ------------------------------------------------------------------ grasps
    def palm_rotation(self, hand: HandModel, yaw_rad: float) -> np.ndarray:
        """World <- palm rotation of the side grasp turned ``yaw_rad`` about the vertical.

        The hand's own mount (``HandModel.mount_rot``: fingers along x, object axis along the palm's y)
        turned half a turn about the finger direction (thumb up), then ``yaw_rad`` about z.
        """
        flip = rot_x(np.pi) if self.thumb_up else np.eye(3)
        return rot_z(yaw_rad) @ flip @ np.asarray(hand.mount_rot, dtype=float)

    def grasp_yaw(self, obj: ObjectSpec, position_m: np.ndarray, object_yaw_rad: float) -> float:
        """Heading (rad) of the fingers for a grasp of ``obj`` at ``position_m``, yaw ``object_yaw_rad``.

        ``approach_yaw_offset_rad`` left of the shoulder-object bearing; for a box, the nearest heading
        at which the palm faces one of its sides (a multiple of 90 deg from its yaw).
        """
        natural = float(np.arctan2(position_m[1], position_m[0])) + self.approach_yaw_offset_rad
        if obj.shape != "box":
            return natural
        k = np.round((natural - object_yaw_rad) / (np.pi / 2))
        return float(object_yaw_rad + k * np.pi / 2)

    def palm_grasp_pose(
        self, hand: HandModel, obj: ObjectSpec, position_m: np.ndarray, object_yaw_rad: float
    ) -> np.ndarray:
        """4x4 world <- palm pose of the grasp of ``obj`` (centre ``position_m``, yaw ``object_yaw_rad``)."""
        rot = self.palm_rotation(hand, self.grasp_yaw(obj, position_m, object_yaw_rad))
        centre = self.grasp_centre_in_palm(hand, obj)
        grasp_point = np.asarray(position_m, dtype=float) + np.array(
            [0.0, 0.0, self.grasp_above_centre_m.get(obj.shape, 0.0)]
        )
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = grasp_point - rot @ centre
        return pose

    def hand_rest_theta(self, hand: HandModel) -> np.ndarray:
        """The hand's relaxed start (actuated coordinates, rad): ``hand_rest_closure`` along its closing path."""
        pinv = np.linalg.pinv(hand.coupling_matrix())
        theta_open, theta_close = pinv @ hand.open_pose, pinv @ hand.close_pose
        return theta_open + self.hand_rest_closure * (theta_close - theta_open)

    def grasp_centre_in_palm(self, hand: HandModel, obj: ObjectSpec) -> np.ndarray:
        """Where the object's grasp point sits in the palm frame (m): the hand's grasp centre and offsets."""
        extra = np.asarray(self.reach_object_offsets_m.get(obj.name, (0.0, 0.0, 0.0)), dtype=float)
        return np.asarray(hand.grasp_centre_m) + np.asarray(hand.object_offset_m(obj.name)) + extra

    def palm_pregrasp_pose(
        self, hand: HandModel, obj: ObjectSpec, position_m: np.ndarray, object_yaw_rad: float
    ) -> np.ndarray:
        """The grasp pose ``approach_m`` back along the fingers: where the reach ends and the approach begins."""
        pose = self.palm_grasp_pose(hand, obj, position_m, object_yaw_rad)
        pose[:3, 3] -= self.approach_m * pose[:3, 2]
        return pose

    def home_palm_pose(self, hand: HandModel) -> np.ndarray:
        """4x4 world <- palm pose of the start posture's palm (what ``home_arm_rad`` reaches)."""
        pose = np.eye(4)
        pose[:3, :3] = self.palm_rotation(hand, self.home_palm_yaw_rad)
        pose[:3, 3] = self.home_palm_m
        return pose


DEFAULT_LAYOUT = ReachGraspLayout()
