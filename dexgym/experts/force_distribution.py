"""The force-distribution step of the tactile force experts (:mod:`dexgym.experts.grasp_force`).

:class:`ForceDistributionMixin` turns one step's touch into actuated torques holding the object (the module
docstring of :mod:`dexgym.experts.grasp_force`, steps 1-4): the contacts located from the pads, the grasp matrix
G and the hand Jacobian J at them (seed 002, eqs. 2.6, 2.10, 2.16), the load the grasp carries from the motor
torques, the force problem with its safety cascade (seed 000, eqs. 8-9; or seed 003's LP), or the grip-margin
problems (:mod:`dexgym.grasp.grip_margin`), and the in-cone squeeze on top.

It is a mixin of :class:`~dexgym.experts.grasp_force.TactileForceController`, which owns the state it reads
(the hand's model ``kin``/``dyn``/``C``, the limits ``tau_max``, the pads, the options) and the per-episode
memory it keeps (``last_feasible``, ``cascade_memory``, ``load_estimate``, ``squeeze_torques``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from dexgym.experts.perception import TactileContacts, tactile_contacts
from dexgym.grasp import ForceOptimizer, GripMarginOptimizer, contact_frames, contact_hand_jacobian, grasp_matrix
from dexgym.grasp.closure import squeeze_force


class ForceDistributionMixin:
    """Contact forces and their actuated torques for one control step (see the module docstring)."""

    #: how the grip target is met: ``margin`` (the forces farthest inside the cones at the grip,
    #: :mod:`dexgym.grasp.grip_margin`; set by ``hold_qp``'s constructor with its margin and
    #: overshoot) or ``squeeze`` (the optimiser's forces plus an in-cone squeeze)
    distribution = "squeeze"

    #: scale the load by the weight the grasp is measured to carry (from the motor torques; ``hold_qp``)
    track_load = False
    #: compute the least-infeasible forces of an infeasible cascade (they are never commanded; off: ~one
    #: solve per infeasible stage, see ForceOptimizer.solve's ``relax``)
    relax = False
    #: steps a cascade may start below its full margin (at the stage feasible last step) before it retries it
    cascade_retry_steps = 10
    #: on an infeasible solve, keep the last feasible torques even if they were for other contacts
    hold_last_feasible = False
    #: contacts (thumb included) before forces are optimised
    min_contacts = 3

    def optimizer(self, n_contacts: int) -> ForceOptimizer:
        if n_contacts not in self._optimizers:
            self._optimizers[n_contacts] = ForceOptimizer(n_contacts, len(self.tau_max), self.n_edges, self.method)
        return self._optimizers[n_contacts]

    def grip_internal_force(self, G: np.ndarray, n_c: int) -> np.ndarray:
        """The internal force (in N(G)) closest to a pure unit squeeze along every contact normal."""
        squeeze = np.zeros(3 * n_c)
        squeeze[0::3] = 1.0
        return squeeze - np.linalg.pinv(G) @ (G @ squeeze)

    def _points_per_finger(self, tc: TactileContacts) -> np.ndarray:
        pts = np.zeros((self.n_fingers, 3))
        pts[tc.fingers] = tc.points
        return pts

    def _contact_mechanics(
        self, obs: dict[str, np.ndarray], q: np.ndarray, tc: TactileContacts
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """At the touched contacts ``tc``: the object's estimated centre (palm frame, m), the grasp matrix G about
        it (seed 002, eq. 2.6), the hand Jacobian J in the contact frames through the coupling (eqs. 2.10, 2.16)
        and the actuated gravity torques g(q) (N m; ``dyn``'s gravity set for this step)."""
        frames = contact_frames(tc.normals)
        centre = self.object_centre(obs, tc.points, tc.normals)
        G = grasp_matrix(tc.points, frames, centre)
        jacp, _ = self.kin.fingertip_jacobians(q, self.palm_pose, self._points_per_finger(tc))
        J = contact_hand_jacobian(jacp[tc.fingers], frames, coupling=self.C)
        return centre, G, J, self.C.T @ self.dyn.gravity_torques(q)

    def solve_forces(
        self,
        obs: dict[str, np.ndarray],
        wrench: np.ndarray,
        grip_target_n: float | None,
    ) -> tuple[np.ndarray | None, dict[str, Any]]:
        """Actuated torques holding the object (None if the contacts cannot), with diagnostics."""
        q, theta, theta_dot = self.actuated_state(obs)
        self.dyn.set_gravity(self.gravity_now())  # g(q) of this step, here and in blended_action
        total, centroid = self.pads.read(obs)
        tc = tactile_contacts(self.kin, q, self.palm_pose, centroid, total, self.threshold)
        diag: dict[str, Any] = {"n_contacts": tc.n, "solve_time_s": 0.0, "status": "none"}
        thumb_in = 0 in tc.fingers.tolist()
        if tc.n < self.min_contacts or not thumb_in:
            if self.hold_last_feasible and self.last_feasible is not None:
                # A contact flickering off must not make a hold fall back to closing (which
                # changes every finger's command at once); the last feasible torques stay.
                diag["status"] = "held"
                return self.last_feasible[1], diag
            return None, diag
        _, G, J, g_act = self._contact_mechanics(obs, q, tc)
        w = wrench.copy()
        # The load the grasp actually carries, from the motor torques (joint torque sensing).
        tau_m = self.motor_torques(theta, theta_dot)
        if tau_m is not None and self.track_load:
            self._track_load(G, J, g_act, tau_m, w)
        opt = self.optimizer(tc.n)
        lim = self.tau_max * (1.0 - self.torque_margin)
        if grip_target_n is not None and self.distribution == "margin":
            f = self._margin_forces(G, J, w, lim, g_act, grip_target_n, tc.n, diag)
            if f is not None:
                tau = J.T @ f + g_act
                diag["mean_normal_force_n"] = float(f[0::3].mean())
                self.last_feasible = (tuple(tc.fingers.tolist()), tau)
                return tau, diag
        sol, f0 = self._cascade(opt, G, J, w, lim, g_act, tc, diag)
        if not sol.feasible and not sol.relaxed:
            # no forces to command (and none to report): the last feasible torques, or hold where touching
            keep = self.last_feasible is not None and (
                self.hold_last_feasible or self.last_feasible[0] == tuple(tc.fingers.tolist())
            )
            return (self.last_feasible[1] if keep else None), diag
        diag["objective"] = float(sol.objective)
        f = sol.forces.reshape(-1) + f0
        f = self._squeezed(f, G, J, g_act, lim, grip_target_n, tc.n)
        tau = J.T @ f + g_act
        diag["mean_normal_force_n"] = float(f[0::3].mean())
        if not sol.feasible:
            # Least-infeasible forces are no command: keep the last feasible torques if there are
            # any for these fingers, else hold the fingers where they touch (tau None). With
            # ``hold_last_feasible`` the last feasible torques are kept whatever fingers they were
            # for: a finger flickering in and out of contact must not make the grasp let go.
            if self.last_feasible is not None and (
                self.hold_last_feasible or self.last_feasible[0] == tuple(tc.fingers.tolist())
            ):
                return self.last_feasible[1], diag
            return None, diag
        self.last_feasible = (tuple(tc.fingers.tolist()), tau)
        # fingers without contact keep closing (their rows of tau are only gravity compensation)
        return tau, diag

    def _track_load(self, G: np.ndarray, J: np.ndarray, g_act: np.ndarray, tau_m: np.ndarray, w: np.ndarray) -> None:
        """Scale the load ``w`` (in place) by the weight the grasp is measured to carry (joint torque sensing)."""
        f_est = np.linalg.lstsq(J.T, tau_m - g_act, rcond=None)[0]
        self.grip_estimate = 0.5 * float(np.maximum(f_est[0::3], 0.0).sum())
        carried = -(G @ f_est)  # the external wrench the contacts balance
        est = carried if self.load_estimate is None else 0.7 * self.load_estimate + 0.3 * carried
        self.load_estimate = est
        # Only the weight is tracked: the carried load's component along the nominal load. The
        # estimate's other components are mostly its own error (contact location, servo
        # friction); resisting them would push the object with a net force and make it creep.
        norm = float(np.linalg.norm(w[:3]))
        if norm > 0:
            along = float(est[:3] @ w[:3]) / norm
            w[:3] *= max(1.0, along / norm)

    def _cascade(
        self,
        opt: ForceOptimizer,
        G: np.ndarray,
        J: np.ndarray,
        w: np.ndarray,
        lim: np.ndarray,
        g_act: np.ndarray,
        tc: TactileContacts,
        diag: dict[str, Any],
    ) -> tuple[Any, np.ndarray]:
        """The force problem by the safety cascade: ``(solution, f0)`` (f = f' + f0), its diagnostics in ``diag``."""
        # A minimum normal force on every touching fingertip (so none goes slack and drifts), by
        # the shift f = f' + f0 with f0 = f_min along each normal: f' >= 0 in its cone puts f in the
        # cone too (the cone is convex and contains f0), G f' = -(w + G f0), tau_u += J^T f0.
        # Safety cascade: the full friction margin first, then a smaller one; then without the
        # minimum force; last the bare friction. Each stage asks only *whether* it is feasible
        # (relax=False: an infeasible stage costs about one solve; no least-infeasible forces are made).
        # A sticky cascade: with the same touching fingers it starts at the stage that was feasible last step
        # (a stricter one that failed there would most likely fail again), and from the full margin again every
        # ``cascade_retry_steps`` steps or when the contacts change -- so a step costs about one solve.
        t0 = time.perf_counter()
        cascade = [(self.min_normal_n, self.mu_safety), (self.min_normal_n, 0.5 * (1.0 + self.mu_safety))]
        cascade += [(0.0, self.mu_safety), (0.0, 0.5 * (1.0 + self.mu_safety)), (0.0, 1.0)]
        fingers = tuple(tc.fingers.tolist())
        # per set of touching fingers: a contact flickering between two sets (a box's edge) keeps both sets' stages
        memory = self.cascade_memory.get(fingers)
        first, age = 0, 0
        same_fingers = memory is not None
        if same_fingers and memory[0] < len(cascade) and memory[1] < self.cascade_retry_steps:
            first, age = memory[0], memory[1] + 1
        n_solves = 0

        def solve_stage(stage: int):
            f_min, factor = cascade[stage]
            f0 = np.zeros(3 * tc.n)
            f0[0::3] = f_min
            sol = opt.solve(
                G, J, w + G @ f0, factor * self.mu_nominal, lim, tau_offset=g_act + J.T @ f0, relax=self.relax
            )
            return sol, f0, f_min, factor

        loosest = None
        if same_fingers and memory[0] == len(cascade):
            # No stage was feasible last step with these fingers. The stages are nested (each one's feasible
            # set holds the stricter ones': f = f' + f0 with f' in a cone lies in the cone), so the loosest
            # alone decides whether any is: one solve for a grasp that stays infeasible (an exact shortcut).
            loosest = solve_stage(len(cascade) - 1)
            n_solves += 1
        if loosest is not None and not loosest[0].feasible:
            sol, f0, f_min, factor = loosest
            stage = len(cascade) - 1
        else:
            for stage in range(first, len(cascade)):
                if loosest is not None and stage == len(cascade) - 1:
                    sol, f0, f_min, factor = loosest  # solved above
                    break
                sol, f0, f_min, factor = solve_stage(stage)
                n_solves += 1
                if sol.feasible:
                    break
        # the next step's start: the stage that was feasible, or len(cascade) when none was
        if len(self.cascade_memory) >= 32:  # a bound (5 fingers: 26 sets of >= 3 contacts with the thumb)
            self.cascade_memory.clear()
        self.cascade_memory[fingers] = (stage if sol.feasible else len(cascade), age if stage == first else 0)
        diag.update(
            solve_time_s=time.perf_counter() - t0,
            status="ok" if sol.feasible else "infeasible",
            method=self.method,
            mu_factor=factor,
            min_normal_n=f_min,
            n_solves=n_solves,  # force problems solved this step (a machine-independent cost)
        )
        return sol, f0

    def _squeezed(
        self,
        f: np.ndarray,
        G: np.ndarray,
        J: np.ndarray,
        g_act: np.ndarray,
        lim: np.ndarray,
        grip_target_n: float | None,
        n_c: int,
    ) -> np.ndarray:
        """``f`` with the squeeze on top (``extra_grip_n``, or up to the grip target), within the torque limits."""
        # A squeeze on top: the internal force (in N(G), so the object's balance is unchanged)
        # deepest inside the friction cones (squeeze_force), per newton of grip (half the summed
        # normal forces). Grasp: a fixed extra grip as a margin against slip; hold: up to the target.
        grip = 0.5 * float(f[0::3].sum())
        extra = self.extra_grip_n if grip_target_n is None else max(0.0, grip_target_n - grip)
        if extra > 0 or (grip_target_n is not None and self.holds_reference):
            unit = squeeze_force(G, self.mu_nominal, self.n_edges)
            if unit is None:  # no internal force inside the cones: the normal squeeze projected on N(G)
                unit = self.grip_internal_force(G, n_c)
                unit = unit / max(0.5 * float(unit[0::3].sum()), 1e-9)
            tau_e = J.T @ unit
            self.squeeze_torques = tau_e  # actuated torques (N m) per newton of grip
        if extra > 0:
            tau0 = J.T @ f + g_act
            with np.errstate(divide="ignore", invalid="ignore"):
                room = np.where(tau_e > 0, (lim - tau0) / tau_e, np.where(tau_e < 0, (-lim - tau0) / tau_e, np.inf))
            f = f + min(extra, max(0.0, float(np.min(room)))) * unit
        return f

    def _margin_forces(
        self,
        G: np.ndarray,
        J: np.ndarray,
        w: np.ndarray,
        lim: np.ndarray,
        g_act: np.ndarray,
        grip_n: float,
        n_c: int,
        diag: dict[str, Any],
    ) -> np.ndarray | None:
        """Stacked contact forces (3 n_c,) for the grip target by :class:`GripMarginOptimizer`, or None.

        The most margin at the target grip; if that is under ``margin_required_n``, the least grip
        that keeps it, if it is at most ``grip_overshoot_n`` above the target; else the most margin
        at that ceiling, or at the target, as long as it is inside the cones; else None (the
        caller's cascade takes over).
        """
        opt = self._margin_optimizers.get(n_c)
        if opt is None:
            opt = self._margin_optimizers[n_c] = GripMarginOptimizer(n_c, len(self.tau_max), self.n_edges)
        mu, f_min = self.mu_nominal, self.min_normal_n
        t0 = time.perf_counter()
        at_grip = opt.solve(G, J, w, mu, lim, g_act, grip_n=grip_n, f_min=f_min)
        chosen, stage = at_grip, "margin_at_grip"
        if not (at_grip.feasible and at_grip.margin_n >= self.margin_required_n):
            least = opt.solve(G, J, w, mu, lim, g_act, margin_n=self.margin_required_n, f_min=f_min)
            ceiling = grip_n + self.grip_overshoot_n
            if least.feasible and least.grip_n <= ceiling:
                chosen, stage = least, "least_grip_for_margin"
            else:
                capped = opt.solve(G, J, w, mu, lim, g_act, grip_n=ceiling, f_min=f_min)
                if capped.feasible and capped.margin_n >= 0.0:
                    chosen, stage = capped, "margin_at_grip_ceiling"
                elif not (at_grip.feasible and at_grip.margin_n >= 0.0):
                    diag["margin_status"] = at_grip.status
                    return None
        diag.update(
            solve_time_s=time.perf_counter() - t0,
            status="ok",
            method="margin",
            stage=stage,
            friction_margin_plan_n=chosen.margin_n,
            grip_plan_n=chosen.grip_n,
        )
        return chosen.forces.reshape(-1)
