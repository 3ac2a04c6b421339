"""One manipulation run of :class:`~dexgym.experts.tactile_two_finger.TactileTwoFingerExpert` (seed 004, Algorithm 1).

:class:`ManipulationRun` (a mixin of the expert: its methods read and write the expert's state) holds a run's
state (its strategy, best index and stop) and one iteration k of it: the state from the pads (lines 6-7), the
stop conditions (line 13: ``optimal``, ``no_improvement``, ``friction``, ``workspace``), the virtual
configuration Q* of the run's strategy or combination (line 8, eq. 25; the joint steps are
:mod:`dexgym.experts.two_finger_steps`), the move with the grip regulated (lines 10-12, eqs. 3-5), the blends
with the ``gq`` step that keep a move inside the friction cones, and the walk back to the run's best
configuration after a stop (steps 2-6 of the expert's docstring).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dexgym.experts.two_finger_steps import (
    along_grasp,
    combine,
    descent_step,
    distance_gradient,
    distance_step,
    ik_in_reach,
    rotation_increment,
    step_gq,
    step_hc,
    step_oe,
)
from dexgym.sdh2.hand import DEG
from dexgym.sdh2.indices import contact_angles, grasp_quality_index, hand_configuration_index, orientation_index
from dexgym.sdh2.pad import PAD_LENGTH_M

STOP_REASONS = ("optimal", "no_improvement", "friction", "workspace", "lost_contact")
#: iterations a pad may go without touching the object before the run stops on ``lost_contact`` (1 s at 20 Hz)
LOST_CONTACT_PATIENCE = 20
#: a move whose ``gq`` weight exceeds this is a grasp-quality recovery (step 6 of the expert's docstring)
RECOVERY_GQ_WEIGHT = 0.8


class ManipulationRun:
    """Mixin of :class:`~dexgym.experts.tactile_two_finger.TactileTwoFingerExpert`: a manipulation run's state and
    its iterations (steps 2-6 of its docstring)."""

    def _begin_run(self, strategy: dict[str, float] | None, goal: np.ndarray) -> None:
        self.strategy = strategy or {"oe": 1.0}
        self.weights = dict(self.strategy)  # eq. 25's weights of the last step (step 4)
        self.gamma_d = float(goal[0]) if self.task == "rotate" else 0.0
        self.gamma_i = self.gamma
        self.run_k = 0
        self.best = math.inf
        self.best_q: np.ndarray | None = None
        self.since_best = 0
        self.stop_reason: str | None = None
        self._returning = False
        self.friction.reset_run()
        self._at_start = True  # no move of the run yet but recoveries: a start past the limit may recover
        self._lost_steps = 0

    def _indices(self, q: np.ndarray, beta: np.ndarray) -> dict[str, float]:
        return {
            "hc": hand_configuration_index(q, self.q0, self.q_min, self.q_max),
            "gq": grasp_quality_index(beta),
            "oe": orientation_index(self.gamma_d, self.gamma, self.gamma_i),
        }

    def _iterate(
        self,
        q: np.ndarray,
        s: np.ndarray,
        comp: np.ndarray,
        forces: np.ndarray,
        saturated: np.ndarray,
        touching: np.ndarray,
        reading: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        diag: dict[str, Any],
    ) -> None:
        ph = self.planar
        if not touching.all():  # a pad lost the object: keep estimating nothing, hold and report
            diag.update({"lost_contact": True})
            self._lost_steps += 1
            if self.stop_reason is None and self._lost_steps >= LOST_CONTACT_PATIENCE:
                # the hold did not bring the pad back (random object 42 at -10 deg: a finger link holds the
                # object, the f3 pad off it for the rest of the episode): the run is over, nothing to walk back on
                self.stop_reason, self._returning = "lost_contact", False
            return
        self._lost_steps = 0
        c, n = ph.contacts(q, s, comp)  # virtual links: contact points and inward normals (fig. 1)
        d_k = float(np.linalg.norm(c[1] - c[0]))  # eq. 1
        beta = contact_angles(c, n)  # eqs. 12-13
        idx = self._indices(q, beta)
        index = sum(w * idx[j] for j, w in self.strategy.items())  # eq. 24
        diag.update(
            {
                "I_hc": idx["hc"],
                "I_gq": idx["gq"],
                "I_oe": idx["oe"],
                "index": index,
                "beta_est": beta.copy(),
                "d_m": d_k,
                "contact_s_m": s.copy(),
            }
        )
        if self.stop_reason is not None:
            if self._returning:
                self._return_step(q, s, comp, forces, saturated, diag)
            return
        # Stop conditions on the index (line 13): optimal, or no improvement for `patience` iterations.
        optimal = all(idx[j] <= self.tolerances[j] for j in self.strategy)
        if not math.isfinite(self.best) or index < self.best - (1e-3 * self.best + 1e-9):
            self.best, self.since_best, self.best_q = index, 0, q.copy()
        else:
            self.since_best += 1
        if optimal:
            self.stop_reason = "optimal"
            return
        if self.since_best >= self.patience:
            self.stop_reason = "no_improvement"
            # worth the walk back only if the run has drifted off its best (a plateau is not)
            self._returning = self.return_to_best and self.best_q is not None and index > 1.05 * self.best
            if self._returning:
                self._return_step(q, s, comp, forces, saturated, diag)
            return
        # The contact leaving the sensing pad: the virtual link (the contact fixed on the pad, the pad's
        # normal as the contact normal) no longer holds there -- a workspace limit of this hand.
        if np.any((s < self.edge_margin_m) | (s > PAD_LENGTH_M - self.edge_margin_m)):
            self._stop("workspace")
            diag["pad_edge"] = True
            return
        # The grasp carried too far from where it was made (the environments count an object 3 cm away
        # from its grasp position as dropped): the hand's own reach for this task.
        mid = 0.5 * (c[0] + c[1])
        if self._mid0 is None:
            self._mid0 = mid.copy()
        if float(np.linalg.norm(mid - self._mid0)) > self.max_travel_m:
            self._stop("workspace")
            diag["travel_limit"] = True
            return
        # Virtual configuration Q* (eqs. 7-10, 14-15, 19-23, 25; the descent of eq. 24 for hc + gq).
        steps: dict[str, np.ndarray] = {}
        if self._descends():
            weights = dict(self.strategy)  # eq. 24's weights, on the indices themselves
            dq = self._descent(q, s, comp, beta)
        else:
            rates = {}
            for name in self.strategy:
                out = self._strategy_step(name, q, s, comp, c, beta)
                if out is None:
                    self._stop("workspace")
                    return
                steps[name], rates[name] = out
            if self.tangent_steps:
                grad_d = distance_gradient(self.planar, q, s, comp)
                for name in steps.keys() & {"hc"}:
                    steps[name] = along_grasp(steps[name], grad_d)
            weights = combine(self.strategy, rates, self.combination)
            dq = sum((weights[j] * steps[j] for j in steps), np.zeros(4))
        self.weights = dict(weights)
        moved = self._move(q, s, comp, d_k, forces, saturated, dq, diag)
        if moved is None:
            self._stop("workspace")
            return
        q_next, beta_next = moved
        # Friction stop: the grasp expected at the targets must stay inside the friction cones.
        if self.friction.violated(beta, beta_next, reading, diag, weights.get("gq", 0.0) > RECOVERY_GQ_WEIGHT):
            avoided = self._avoid_friction(q, s, comp, d_k, c, beta, forces, saturated, dq, steps, reading, diag)
            if avoided is None:
                self._stop("friction")
                if self.run_k == 0:  # the run has not moved: it stands at its best, nothing to walk back
                    self._returning = False
                self.friction.remember(beta, reading)
                return
            q_next = avoided
            recovered = diag["friction_blend"] > RECOVERY_GQ_WEIGHT
            self._at_start &= recovered
            if recovered:
                # a recovery (the margin restored by a ``gq`` step) is a detour, not a failure to improve:
                # the no-improvement clock and the best configuration start again from the recovered grasp
                self.best, self.best_q, self.since_best = math.inf, None, 0
        else:
            self._at_start = False
        self.friction.remember(beta, reading)
        self._q_cmd = q_next
        self.run_k += 1

    def _stop(self, reason: str) -> None:
        """End the run on a motion constraint; go back to its best configuration (``return_to_best``)."""
        self.stop_reason = reason
        self._returning = self.return_to_best and self.best_q is not None

    def _move(
        self,
        q: np.ndarray,
        s: np.ndarray,
        comp: np.ndarray,
        d_k: float,
        forces: np.ndarray,
        saturated: np.ndarray,
        dq: np.ndarray,
        diag: dict[str, Any],
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Lines 10-12: from ``Q* = q + dq`` to the next joints, with the grip regulated (eqs. 3-5).

        Returns the joints and the contact angles expected there, or None outside the workspace.
        """
        ph = self.planar
        c_star, _ = ph.contacts(q + dq, s, comp)
        r = 0.5 * (c_star[0] + c_star[1])
        delta = c_star - r
        delta /= np.linalg.norm(delta, axis=1, keepdims=True)
        e = float(forces.mean()) - self.grip_force_n
        dd = distance_step(e, self.lam)
        if e < 0 and saturated.any():
            dd = 0.0  # the reading under-estimates a saturated pad: do not push for more (section 4.1)
        dd = float(np.clip(dd, -self.max_dd, self.max_dd))
        targets = r + 0.5 * (d_k + dd) * delta
        solved = ik_in_reach(ph, targets, s, q + dq, comp, self.reach_shift_m)
        diag.update({"dd_m": dd, "e_n": e})
        if solved is None:
            return None
        q_next, targets = solved
        _, n_next = ph.contacts(q_next, s, comp)
        # the friction stop's prediction keeps seed 004's virtual links (the contacts fixed on the pads), which
        # predict larger changes of beta than the rolling contacts: with those here too, one of the 200 Rotate runs
        # of benchmarks/tactile_two_finger.py slipped before its stop
        beta_next = contact_angles(targets, n_next)
        diag["beta_next"] = beta_next.copy()
        return q_next, beta_next

    def _descends(self) -> bool:
        """Whether this run's step is the descent of I_cq (``combination="descent"``, ``hc`` with ``gq``)."""
        return self.combination == "descent" and len(self.strategy) > 1 and self.strategy.keys() <= {"hc", "gq"}

    def _descent(self, q: np.ndarray, s: np.ndarray, comp: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """The combined strategy's step: the descent of I_cq (:func:`~dexgym.experts.two_finger_steps.descent_step`)."""
        grad_d = distance_gradient(self.planar, q, s, comp)
        return descent_step(
            self.planar, q, s, comp, beta, grad_d, self.strategy, self.q0, self.q_min, self.q_max,
            self.tolerances["gq"], self.rolling,
        )  # fmt: skip

    def _strategy_step(
        self, name: str, q: np.ndarray, s: np.ndarray, comp: np.ndarray, c: np.ndarray, beta: np.ndarray
    ) -> tuple[np.ndarray, float] | None:
        """Strategy ``name``'s joint step and its rate (:mod:`dexgym.experts.two_finger_steps`); None where the
        ``oe`` step finds no joints."""
        if name == "hc":
            return step_hc(q, self.q0, self.q_min, self.q_max)
        if name == "gq":
            return step_gq(self.planar, q, s, comp, beta)
        return step_oe(
            self.planar, q, s, comp, c, self.gamma_d, self.gamma, self.gamma_i, self.dgamma, self.reach_shift_m
        )

    def _avoid_friction(
        self,
        q: np.ndarray,
        s: np.ndarray,
        comp: np.ndarray,
        d_k: float,
        c: np.ndarray,
        beta: np.ndarray,
        forces: np.ndarray,
        saturated: np.ndarray,
        dq: np.ndarray,
        steps: dict[str, np.ndarray],
        reading: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        diag: dict[str, Any],
    ) -> np.ndarray | None:
        """A move that keeps the friction margin: the run's step blended with the ``gq`` step (eq. 25).

        Seed 004 stops at the friction limit. Lowering |beta_i| while the run goes on is a combination of
        strategies (section 3.4); the blend ``(1 - w) dQ + w dQ_gq`` with the smallest ``w`` of
        ``friction_blends`` whose move is inside the cones and still advances the run's own index
        (predicted by the hand's model) is taken; ``w = 1`` (a pure ``gq`` step, the paper's examples 1-4
        order: grasp quality before orientation) only has to stay inside. None when no blend does.
        """
        if not self.friction_blends or "gq" in self.strategy:
            return None
        out = step_gq(self.planar, q, s, comp, beta)
        dq_gq = out[0]
        past_limit = bool(self.friction.past_limit(beta, reading).any())
        for w in self.friction_blends:
            trial = (1.0 - w) * dq + w * dq_gq
            scratch: dict[str, Any] = {}
            moved = self._move(q, s, comp, d_k, forces, saturated, trial, scratch)
            # from a start past the limit, a mostly-``gq`` blend is a recovery move (as the run's own gq steps);
            # later in a run a contact past the limit stops it: the estimate is a lower bound (slip seen there)
            recovering = w > RECOVERY_GQ_WEIGHT and past_limit and self._at_start
            recovering &= self.rotation_recovery or "oe" not in self.strategy
            if moved is None or self.friction.violated(beta, moved[1], reading, scratch, recovering=recovering):
                continue
            if w < 1.0 and not self._advances(q, s, comp, moved[0]):
                continue  # a pure ``gq`` step (w = 1) only restores the margin: the run goes on after it
            diag.update(scratch)
            diag["friction_blend"] = w
            return moved[0]
        return None

    def _advances(self, q: np.ndarray, s: np.ndarray, comp: np.ndarray, q_next: np.ndarray) -> bool:
        """Whether moving to ``q_next`` is predicted to lower the run's index (I_oe, or I_hc)."""
        if "oe" in self.strategy:
            turn = rotation_increment(self.planar, q, s, comp, q_next, s, comp, self.substeps)
            return turn * (self.gamma_d - self.gamma) > 0.0
        if "hc" in self.strategy:
            now = hand_configuration_index(q, self.q0, self.q_min, self.q_max)
            return hand_configuration_index(q_next, self.q0, self.q_min, self.q_max) < now
        return False

    def _return_step(
        self,
        q: np.ndarray,
        s: np.ndarray,
        comp: np.ndarray,
        forces: np.ndarray,
        saturated: np.ndarray,
        diag: dict[str, Any],
    ) -> None:
        """After a no-improvement stop: step back towards the run's best configuration (eq. 10's law with
        Q0 = the best configuration, at most 1 deg, the grip regulated as in every iteration)."""
        diff = (self.best_q - q) / DEG
        norm = float(np.linalg.norm(diff))
        if norm < 0.05:
            self._returning = False
            return
        c, _ = self.planar.contacts(q, s, comp)
        moved = self._move(q, s, comp, float(np.linalg.norm(c[1] - c[0])), forces, saturated,
                           math.tanh(norm) / norm * diff * DEG, diag)  # fmt: skip
        if moved is None:
            self._returning = False
            return
        self._q_cmd = moved[0]
