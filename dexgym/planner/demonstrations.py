"""Generated human-like reach-to-grasp demonstrations for the arm-hand system (seed 003, section 9.3.1).

Seed 003 records five people reaching for and grasping objects (magnetic trackers on shoulder,
elbow and wrist, a data glove) and maps every sample onto the robot with the anthropomorphic NLP
of section 9.3.2. There is no human motion data here, so the *human* side is generated from the
three regularities human reaching is known for, and then mapped exactly as seed 003 maps it:

1. **Wrist path**: a minimum-jerk time law (Flash & Hogan 1985: ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``,
   a bell-shaped speed) along the path's arc length: a gently curved *transport* -- a quadratic Bezier
   curve from the start palm pose to the pre-grasp (the grasp pose ``layout.approach_m`` back along
   the fingers) whose last tangent is the approach direction -- then the straight *approach* along
   the fingers to the grasp (people close in on an object along the grasp's axis, in the movement's
   deceleration); the palm's orientation turns with the same time law (slerp), completed by
   ``orient_by`` of the transport.
2. **Elbow posture**: the person's elbow for every wrist position, from
   :func:`~dexgym.planner.anthropomorphic.human_elbow` (the elbow hangs, turned out by the swivel
   angle), which the mapping NLP (eqs. 9.5-9.7) then pulls the robot's elbow towards.
3. **Hand**: the grasp aperture opens during the transport and peaks at ``aperture_peak`` of it (about
   60-70 % of the movement, Jeannerod 1984), then the hand closes *along the synergy* -- the principal
   component of the shipped DLR/HIT II synergy fit (:mod:`dexgym.hands.synergy`) most aligned with the
   hand's closing path -- to the pre-contact preshape, ``preshape_closure`` along it, reached at the
   pre-grasp and kept through the approach. The tactile grasp (closing until the pads feel the
   object) starts at the grasp; it is not part of the reach.

Each demonstration draws its own *style* (:class:`DemoStyle`): duration, elbow swivel, path
curvature, aperture timing and preshape -- the variability between a person's trials and between
people. The output is the robot's trajectory of actuated coordinates (the arm's 7 joints, then the
hand's actuated joints), sampled at the control period; its part up to the pre-grasp
(:attr:`Demonstration.x_reach`) is the data the navigation-function models of
:mod:`dexgym.planner.navigation` are trained on (they reach the pre-grasp; the approach is a straight
line in both). ``dexgym.collect`` records their execution in the
simulator like any dataset (the ``reach_grasp_demo`` expert plays them back, then grasps and lifts).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from dexgym.arms.kinematics import ArmHandKinematics
from dexgym.arms.model import ArmModel
from dexgym.arms.workspace import ReachGraspLayout
from dexgym.hands.model import HandModel
from dexgym.objects import ObjectSpec
from dexgym.planner.anthropomorphic import AnthropomorphicIK, MappingWeights, human_elbow


def minimum_jerk(tau: np.ndarray | float) -> np.ndarray:
    """Flash & Hogan's minimum-jerk time law ``10 tau^3 - 15 tau^4 + 6 tau^5`` on [0, 1] (clipped)."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t * t)


def slerp_matrix(r0: np.ndarray, r1: np.ndarray, s: float) -> np.ndarray:
    """Rotation ``s`` of the way from ``r0`` to ``r1`` along the shortest arc (3x3 matrices)."""
    rel = r0.T @ r1
    angle = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-9:
        return r0.copy()
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    if np.linalg.norm(axis) < 1e-9:  # a half turn: the axis from the symmetric part
        w, v = np.linalg.eigh(rel + rel.T)
        axis = v[:, np.argmax(w)]
    axis = axis / np.linalg.norm(axis)
    a = s * angle
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return r0 @ (np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k)


@dataclass(frozen=True)
class DemoStyle:
    """How one demonstration moves (drawn per demonstration by :func:`draw_style`).

    Attributes:
        duration_s: reach time (s).
        swivel_rad: the elbow's swivel out from its lowest point.
        curvature_m: the transport's curvature: the Bezier control point's distance back from the
            pre-grasp along the approach direction (m).
        orient_by: fraction of the transport by which the palm has turned to its grasp orientation.
        aperture_peak: fraction of the transport at which the hand is open widest.
        preshape_closure: the preshape, along the closing synergy (fraction of the closing path's length).
    """

    duration_s: float = 2.0
    swivel_rad: float = 60 * np.pi / 180
    curvature_m: float = 0.15
    orient_by: float = 0.8
    aperture_peak: float = 0.62
    preshape_closure: float = 0.02


def draw_style(rng: np.random.Generator, nominal: DemoStyle | None = None) -> DemoStyle:
    """A demonstration's style: the nominal one varied as a person's trials vary."""
    n = nominal or DemoStyle()
    return DemoStyle(
        duration_s=float(n.duration_s * rng.uniform(0.85, 1.15)),
        swivel_rad=float(n.swivel_rad + rng.normal(0.0, 6 * np.pi / 180)),
        curvature_m=float(n.curvature_m * rng.uniform(0.7, 1.3)),
        orient_by=float(np.clip(n.orient_by + rng.normal(0.0, 0.05), 0.6, 1.0)),
        aperture_peak=float(np.clip(n.aperture_peak + rng.normal(0.0, 0.04), 0.45, 0.8)),
        preshape_closure=float(np.clip(n.preshape_closure + rng.normal(0.0, 0.005), 0.0, 0.03)),
    )


@dataclass
class Demonstration:
    """One generated reach: the robot's actuated coordinates over time.

    Attributes:
        object_name: the object reached for.
        object_pos_m, object_yaw_rad: its pose.
        time_s: (n,) sample times from 0 to the duration.
        pregrasp_index: the sample at which the pre-grasp is reached (the approach follows).
        q_arm: (n, 7) arm joints (rad).
        theta_hand: (n, n_hand_actuators) the hand's actuated coordinates (rad).
        palm: (n, 4, 4) the palm poses the mapping was asked for.
        elbow_error_m: (n,) distance of the robot's elbow from the human's.
        style: how it moved.
    """

    object_name: str
    object_pos_m: np.ndarray
    object_yaw_rad: float
    time_s: np.ndarray
    pregrasp_index: int
    q_arm: np.ndarray
    theta_hand: np.ndarray
    palm: np.ndarray
    elbow_error_m: np.ndarray
    style: DemoStyle

    @property
    def x(self) -> np.ndarray:
        """(n, 7 + n_hand_actuators) the system's actuated coordinates."""
        return np.concatenate([self.q_arm, self.theta_hand], axis=1)

    @property
    def x_reach(self) -> np.ndarray:
        """The reach up to the pre-grasp (the NF models' data; its last row is their goal)."""
        return self.x[: self.pregrasp_index + 1]

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {
            "object_pos_m": self.object_pos_m,
            "object_yaw_rad": np.array(self.object_yaw_rad),
            "time_s": self.time_s,
            "pregrasp_index": np.array(self.pregrasp_index),
            "q_arm": self.q_arm,
            "theta_hand": self.theta_hand,
            **{f"style_{k}": np.array(v) for k, v in asdict(self.style).items()},
        }


def closing_synergy(hand: HandModel) -> np.ndarray:
    """Unit direction (actuated coordinates) along which the hand closes in the demonstrations.

    For the DLR/HIT II: the principal component of the shipped synergy fit most aligned with the
    hand's closing path (open pose -> closed pose); for other hands, the closing path itself.
    """
    pinv = np.linalg.pinv(hand.coupling_matrix())
    path = pinv @ hand.close_pose - pinv @ hand.open_pose
    path = path / np.linalg.norm(path)
    if hand.name == "dlr_hit2":
        from dexgym.hands.synergy import SynergyFit

        comps = SynergyFit.load().components
        k = int(np.argmax(np.abs(comps @ path)))
        d = comps[k] * np.sign(comps[k] @ path)
        return d / np.linalg.norm(d)
    return path


class DemoGenerator:
    """Human-like reach-to-grasp demonstrations of ``arm`` + ``hand`` in ``layout`` (module docstring).

    Args:
        layout: the workspace.
        arm, hand: the robot.
        dt_s: sample period (s): the environments' control period.
        weights: the mapping's weights (eq. 9.5).
    """

    def __init__(
        self,
        layout: ReachGraspLayout,
        arm: ArmModel,
        hand: HandModel,
        dt_s: float = 0.04,
        weights: MappingWeights | None = None,
    ) -> None:
        self.layout, self.arm, self.hand = layout, arm, hand
        self.dt_s = float(dt_s)
        self.kin = ArmHandKinematics(arm, hand)
        self.ik = AnthropomorphicIK(self.kin, weights)
        pinv = np.linalg.pinv(hand.coupling_matrix())
        self.theta_open = pinv @ hand.open_pose
        self.theta_close = pinv @ hand.close_pose
        self.synergy = closing_synergy(hand)
        self.lo_hand, self.hi_hand = hand.actuated_ranges.T
        self._wrist_offset = arm.chain.joints[-1].dh.d_m  # flange -> wrist centre, along the flange z

    # ------------------------------------------------------------------ pieces
    def human_elbow_for(self, palm: np.ndarray, swivel_rad: float) -> np.ndarray:
        """The human elbow for a palm pose (the wrist centre behind the flange)."""
        flange = palm @ np.linalg.inv(self.arm.hand_mount_matrix)
        wrist = flange[:3, 3] - self._wrist_offset * flange[:3, 2]
        upper, fore = self.layout.segment_lengths_m
        return human_elbow(self.layout.shoulder_m, wrist, upper, fore, swivel_rad, self.layout.elbow_lateral)

    def preshape(self, hand: HandModel, closure: float) -> np.ndarray:
        """The pre-contact preshape: the object's open pose, ``closure`` along the closing synergy."""
        pinv = np.linalg.pinv(hand.coupling_matrix())
        theta_open = pinv @ hand.open_pose
        length = float(np.linalg.norm(pinv @ hand.close_pose - theta_open))
        return np.clip(theta_open + closure * length * self.synergy, self.lo_hand, self.hi_hand)

    def grasp_configuration(
        self,
        obj: ObjectSpec,
        hand: HandModel,
        position_m: np.ndarray,
        object_yaw_rad: float,
        q_arm_guess: np.ndarray,
        style: DemoStyle | None = None,
        continuation_steps: int = 6,
        pregrasp: bool = False,
    ) -> tuple[np.ndarray, float]:
        """The goal configuration x_d (arm by eq. 9.6 at the grasp pose, hand at the preshape) and its palm error (m).

        From a guess whose palm is far (> 5 cm) from the grasp, the mapping is continued along a straight
        palm path in ``continuation_steps`` (each solve warm-started from the last): the posture stays
        on the branch of the guess's, as along a demonstration. ``pregrasp``: at the pre-grasp pose instead.
        """
        style = style or DemoStyle()
        pose_of = self.layout.palm_pregrasp_pose if pregrasp else self.layout.palm_grasp_pose
        goal = pose_of(hand, obj, position_m, object_yaw_rad)
        q = np.asarray(q_arm_guess, dtype=float)
        start = self.kin.palm_pose(q)
        steps = continuation_steps if np.linalg.norm(start[:3, 3] - goal[:3, 3]) > 0.05 else 1
        for i in range(1, steps + 1):
            s = i / steps
            pose = np.eye(4)
            pose[:3, 3] = (1 - s) * start[:3, 3] + s * goal[:3, 3]
            pose[:3, :3] = slerp_matrix(start[:3, :3], goal[:3, :3], s)
            res = self.ik.solve(pose, self.human_elbow_for(pose, style.swivel_rad), q)
            q = res.q
        return np.concatenate([q, self.preshape(hand, style.preshape_closure)]), res.position_error_m

    # ------------------------------------------------------------------ a demonstration
    def generate(
        self,
        obj: ObjectSpec,
        hand: HandModel,
        position_m: np.ndarray,
        object_yaw_rad: float,
        q_arm_start: np.ndarray,
        theta_hand_start: np.ndarray,
        style: DemoStyle | None = None,
    ) -> Demonstration:
        """A reach from the start configuration to the grasp of ``obj`` at ``position_m`` (yaw in rad).

        ``hand`` is the hand preshaped for the object (``HandModel.for_object``), as the environment's.
        """
        style = style or DemoStyle()
        q0 = np.asarray(q_arm_start, dtype=float)
        p0 = self.kin.palm_pose(q0)
        goal = self.layout.palm_grasp_pose(hand, obj, position_m, object_yaw_rad)
        axis = goal[:3, 2]  # the approach: along the fingers
        pre = goal[:3, 3] - self.layout.approach_m * axis
        control = pre - style.curvature_m * axis
        # the path by arc length: the Bezier transport (tabulated), then the straight approach
        u = np.linspace(0.0, 1.0, 401)[:, None]
        bez = (1 - u) ** 2 * p0[:3, 3] + 2 * u * (1 - u) * control + u**2 * pre
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(bez, axis=0), axis=1))])
        transport = float(arc[-1])
        total = transport + self.layout.approach_m
        n = max(2, int(round(style.duration_s / self.dt_s)) + 1)
        times = np.linspace(0.0, style.duration_s, n)
        tau = times / style.duration_s
        sigma = minimum_jerk(tau) * total
        q_arm = np.zeros((n, self.kin.n_arm))
        palms = np.zeros((n, 4, 4))
        elbow_err = np.zeros(n)
        q = q0.copy()
        pregrasp_index = n - 1
        for i in range(n):
            pose = np.eye(4)
            if sigma[i] <= transport:
                pose[:3, 3] = [np.interp(sigma[i], arc, bez[:, j]) for j in range(3)]
            else:
                pregrasp_index = min(pregrasp_index, i - 1 if i > 0 else 0)
                pose[:3, 3] = pre + (sigma[i] - transport) * axis
            turn = float(minimum_jerk(sigma[i] / (style.orient_by * max(transport, 1e-9))))
            pose[:3, :3] = slerp_matrix(p0[:3, :3], goal[:3, :3], turn)
            if i == 0:
                q_arm[i], palms[i] = q0, p0
                continue
            res = self.ik.solve(pose, self.human_elbow_for(pose, style.swivel_rad), q)
            q = res.q
            q_arm[i], palms[i], elbow_err[i] = q, pose, res.elbow_distance_m
        theta_pre = self.preshape(hand, style.preshape_closure)
        pinv = np.linalg.pinv(hand.coupling_matrix())
        theta_open = pinv @ hand.open_pose
        tau_pre = max(tau[pregrasp_index], 1e-9)  # the hand's profile runs over the transport
        t_a = style.aperture_peak * tau_pre
        opening = minimum_jerk(tau / t_a)[:, None]
        closing = minimum_jerk((tau - t_a) / (tau_pre - t_a))[:, None]
        th0 = np.asarray(theta_hand_start, dtype=float)
        theta = np.where(
            tau[:, None] <= t_a, th0 + opening * (theta_open - th0), theta_open + closing * (theta_pre - theta_open)
        )
        return Demonstration(
            object_name=obj.name,
            object_pos_m=np.asarray(position_m, dtype=float),
            object_yaw_rad=float(object_yaw_rad),
            time_s=times,
            pregrasp_index=int(pregrasp_index),
            q_arm=q_arm,
            theta_hand=theta,
            palm=palms,
            elbow_error_m=elbow_err,
            style=style,
        )
