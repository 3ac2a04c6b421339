"""Rolling manipulation with fingers that let go: the holding set shrinks when a finger runs out of room.

With rolling contacts (:mod:`dexgym.planner.contacts`) each holding finger's joints follow from the object's pose
and its own contact history alone -- the fingers are coupled only through the forces they share. A finger whose
joint reaches its limit therefore blocks the motion for every finger, although the others could go on. A
:class:`HoldingPlanner` steps the rolling plan (:class:`~dexgym.planner.manipulation.SensitivityPlanner`) of the
fingers that hold the object; when a step stays infeasible after its retries (each halving the step), it lets go
of one finger -- the non-kept finger with the least joint margin first -- lifts it off along its contact normal
(:data:`LIFT_M`) and holds it there, and goes on with the others, down to ``min_fingers``. Each holding set is its
own grasp NLP over the sub-hand of its fingers (:meth:`dexgym.hands.HandModel.sub_hand`), built on first use.

Whole-hand quantities (actuated angles, servo set-points, torques) put the holding fingers' planned values, the
released fingers' lifted posture and the parked fingers' pose (``parked_theta``) side by side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dexgym.hands.model import HandModel
from dexgym.kinematics import HandKinematics
from dexgym.objects import ObjectSpec
from dexgym.planner.manipulation import SensitivityPlanner
from dexgym.planner.nlp import GraspNLP, GraspSolution, NLPOptions, SynergyActuation

#: a released fingertip backs off this far along its contact normal (m)
LIFT_M = 0.003
#: a planned grasp counts as feasible below this constraint violation (constraint units: m, N, N^2)
FEASIBLE_VIOLATION = 1e-4


@dataclass
class HoldingSet:
    """The planner of one set of holding fingers.

    Attributes:
        fingers: indices of the holding fingers in the whole hand (its order).
        actuators: the whole hand's actuator indices of the sub-hand, in the sub-hand's order.
        nlp / planner: the rolling grasp NLP over the sub-hand and its sensitivity planner.
    """

    fingers: np.ndarray
    actuators: np.ndarray
    nlp: GraspNLP
    planner: SensitivityPlanner


@dataclass
class HoldingPlanner:
    """Rolling plans whose holding set shrinks when it must (see the module docstring).

    Attributes:
        hand, obj: the whole hand and the object.
        fingers: the fingers that hold the object at the start (names).
        options: the rolling NLP's options.
        parked_theta: (n_a,) actuated angles of the whole hand for the fingers that never hold (rad).
        keep: fingers never released (names; the thumb opposes all others).
        min_fingers: the least number of holding fingers.
        release: whether fingers may be released at all.
        retries: halvings of an infeasible step before a finger is released.
        synergy: the holding fingers' synergy subspace (a synergy hand: no finger can be released alone).
        pose_weight: a pose-free NLP's weight (:class:`~dexgym.planner.GraspNLP`).
        method / corrector_iterations / hessian_refresh: of the
            :class:`~dexgym.planner.manipulation.SensitivityPlanner`.
    """

    hand: HandModel
    obj: ObjectSpec
    fingers: tuple[str, ...]
    options: NLPOptions
    parked_theta: np.ndarray
    keep: tuple[str, ...] = ("thumb",)
    min_fingers: int = 3
    release: bool = True
    retries: int = 2
    synergy: SynergyActuation | None = None
    pose_weight: float | None = None
    method: str = "sensitivity"
    corrector_iterations: int = 1
    hessian_refresh: int = 1
    _sets: dict[tuple[int, ...], HoldingSet] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.synergy is not None:
            self.release = False
        self.kin = HandKinematics(self.hand)
        self.coupling = self.hand.coupling_matrix()
        self._c_pinv = np.linalg.pinv(self.coupling)
        start = tuple(sorted(self.hand.finger_names.index(n) for n in self.fingers))
        self.initial = start
        self.reset()

    def reset(self) -> None:
        """Back to the initial holding set, nothing released, no grasp."""
        self.current = self.holding_set(self.initial)
        self.sol: GraspSolution | None = None
        #: released finger index -> its lifted actuated angles (that finger's actuators, rad)
        self.lifted: dict[int, np.ndarray] = {}
        self.releases: list[str] = []

    @property
    def steps(self) -> int:
        """Sensitivity steps taken by every holding set's planner since construction."""
        return sum(s.planner.stats.steps for s in self._sets.values())

    # ------------------------------------------------------------------ holding sets
    def holding_set(self, fingers: tuple[int, ...]) -> HoldingSet:
        """The planner of a set of holding fingers (whole-hand finger indices), built on first use."""
        if fingers not in self._sets:
            names = tuple(self.hand.finger_names[i] for i in fingers)
            sub = self.hand.sub_hand(names)
            joints = {a.joint for a in sub.actuators}
            actuators = np.array([k for k, a in enumerate(self.hand.actuators) if a.joint in joints])
            nlp = GraspNLP(
                sub,
                self.obj,
                options=self.options,
                synergy=self.synergy,
                contact_model="rolling",
                pose_weight=self.pose_weight,
            )
            planner = SensitivityPlanner(
                nlp,
                method=self.method,
                corrector_iterations=self.corrector_iterations,
                hessian_refresh=self.hessian_refresh,
                fallback_violation=FEASIBLE_VIOLATION,
                fallback_max_iter=30,
            )
            self._sets[fingers] = HoldingSet(np.array(fingers), actuators, nlp, planner)
        return self._sets[fingers]

    @property
    def nlp(self) -> GraspNLP:
        return self.current.nlp

    @property
    def holding_names(self) -> tuple[str, ...]:
        return tuple(self.hand.finger_names[i] for i in self.current.fingers)

    # ------------------------------------------------------------------ planning
    def first_grasp(
        self,
        a0: np.ndarray,
        rot0: np.ndarray,
        theta: np.ndarray,
        held: tuple[np.ndarray, np.ndarray],
        mass_kg: float | None = None,
    ) -> GraspSolution:
        """The first grasp at pose ``a0`` from the whole hand's actuated angles ``theta`` and the holding fingers'
        held contacts (``(c_ref, d_ref)``, one row per holding finger in the hand's order)."""
        hs = self.current
        self.sol = hs.planner.first_grasp(a0, rot0, theta[hs.actuators], held=held, mass_kg=mass_kg)
        return self.sol

    def start_from(self, sol: GraspSolution, fingers: tuple[int, ...] | None = None, lifted=None) -> None:
        """Hold ``sol`` (a grasp of the holding set ``fingers``' NLP, default the initial set) as the plan's current
        grasp, with the released fingers' lifted postures ``lifted`` (a :meth:`snapshot`'s)."""
        self.current = self.holding_set(self.initial if fingers is None else tuple(fingers))
        self.sol = sol
        self.lifted = dict(lifted or {})

    def snapshot(self) -> tuple[GraspSolution, tuple[int, ...], dict[int, np.ndarray]]:
        """``(grasp, holding fingers, lifted postures)``: what :meth:`start_from` takes back."""
        return self.sol, tuple(int(i) for i in self.current.fingers), dict(self.lifted)

    @staticmethod
    def feasible(sol: GraspSolution) -> bool:
        return bool(sol.success and sol.violation < FEASIBLE_VIOLATION and np.all(np.isfinite(sol.x)))

    def step(self, a_new: np.ndarray, release: bool = True) -> str:
        """Step the plan towards the pose ``a_new`` (retries halve the step; then, if ``release`` and the planner
        allows it, a finger may be released).

        Returns the status: the planner's (``corrected``, ``predicted``, ipopt's for a fallback),
        ``released:<finger>`` when a finger let go on the way, or ``infeasible`` (the plan stays where it was).
        """
        new = self._try(self.current, self.sol, a_new)
        if new is not None:
            self.sol = new
            return "resolved" if self.current.planner.method == "resolve" else new.status
        if not (self.release and release) or self.synergy is not None:  # a synergy hand moves its fingers together
            return "infeasible"
        for finger in self._release_order():
            reduced = tuple(int(i) for i in self.current.fingers if i != finger)
            hs = self.holding_set(reduced)
            sol = self._transfer(self.sol, self.current, hs)
            new = None if sol is None else self._try(hs, sol, a_new)
            if new is not None:
                self.lifted[finger] = self._lift(finger)  # from the grasp it lets go of
                self.releases.append(self.hand.finger_names[finger])
                self.current, self.sol = hs, new
                return f"released:{self.hand.finger_names[finger]}"
        return "infeasible"

    def _try(self, hs: HoldingSet, sol: GraspSolution, a_new: np.ndarray) -> GraspSolution | None:
        """The step of ``hs``'s plan from ``sol`` towards ``a_new``, halved up to ``retries`` times; None if none
        of them is feasible."""
        a_last = hs.nlp.pose_of(sol.p)
        for attempt in range(self.retries + 1):
            new = hs.planner.step(sol, a_last + (np.asarray(a_new) - a_last) * 0.5**attempt)
            if self.feasible(new):
                return new
        return None

    def _release_order(self) -> list[int]:
        """Holding fingers that may let go, the one with the least joint margin first."""
        if len(self.current.fingers) <= self.min_fingers:
            return []
        nlp = self.current.nlp
        theta = nlp.split(self.sol.x)["theta"]
        lo, hi = nlp.ranges.T
        margin = np.minimum(theta - lo, hi - theta)
        act_finger = nlp.hand.actuator_fingers
        out = []
        for local, finger in enumerate(self.current.fingers):
            if self.hand.finger_names[finger] in self.keep:
                continue
            out.append((float(margin[act_finger == local].min()), int(finger)))
        return [f for _, f in sorted(out)]

    def _transfer(self, sol: GraspSolution, src: HoldingSet, dst: HoldingSet) -> GraspSolution | None:
        """``sol`` of ``src``'s NLP as a grasp of ``dst``'s (a subset of its fingers), re-solved there."""
        keep = np.isin(src.fingers, dst.fingers)
        s_nlp, d_nlp = src.nlp, dst.nlp
        parts = s_nlp.split(sol.x)
        x = np.zeros(d_nlp.layout.nx)
        lay = d_nlp.layout.x
        x[lay["theta"]] = parts["theta"][np.isin(src.actuators, dst.actuators)]
        x[lay["f"]] = parts["f"][keep].reshape(-1)
        x[lay["u"]] = parts["u"][keep].reshape(-1)
        for name in ("sigma", "pose"):
            if name in lay:
                x[lay[name]] = parts[name]
        c_ref, d_ref = s_nlp.held_contacts(sol.x, sol.p)
        p = d_nlp.parameters(
            s_nlp.pose_of(sol.p),
            np.asarray(sol.p[s_nlp.layout.p["rot0"]]).reshape(3, 3),
            c_ref=c_ref[keep],
            d_ref=d_ref[keep],
            mass_kg=float(sol.p[s_nlp.layout.p["mass"]][0]),
            mu=float(sol.p[s_nlp.layout.p["mu"]][0]),
        )
        new = d_nlp.solve(p, x, max_iter=80)
        if not self.feasible(new):
            return None
        return dst.planner.hold_own_contacts(new)

    def _lift(self, finger: int) -> np.ndarray:
        """The released finger's actuated angles moved back ``LIFT_M`` along its contact normal (its actuators)."""
        hs = self.current
        local = int(np.nonzero(hs.fingers == finger)[0][0])
        theta = self.theta()
        q = self.coupling @ theta
        det = hs.nlp.details(self.sol.x, self.sol.p)
        jacp, _ = self.kin.fingertip_jacobians(q)
        cols = np.array([k for k in range(self.hand.n_actuators) if self.hand.actuator_fingers[k] == finger])
        j = jacp[finger] @ self.coupling[:, cols]
        lo, hi = self.hand.actuated_ranges[cols].T
        return np.clip(theta[cols] + np.linalg.pinv(j) @ (-LIFT_M * det["normals"][local]), lo, hi)

    # ------------------------------------------------------------------ the whole hand
    def theta(self) -> np.ndarray:
        """(n_a,) actuated angles of the whole hand: planned, lifted (released fingers) or parked (rad)."""
        out = self.parked_theta.copy()
        for finger, lifted in self.lifted.items():
            out[self.hand.actuator_fingers == finger] = lifted
        out[self.current.actuators] = self.current.nlp.split(self.sol.x)["theta"]
        return out

    def whole(self, values: np.ndarray, rest: np.ndarray | None = None) -> np.ndarray:
        """A vector over the whole hand's actuators: ``values`` (the holding set's) on its actuators, ``rest``
        (default :meth:`theta`) elsewhere."""
        out = self.theta() if rest is None else np.array(rest, dtype=float)
        out[self.current.actuators] = values
        return out
