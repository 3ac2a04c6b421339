"""How ``sensitivity_planner`` executes its planned grasps (:mod:`dexgym.experts.sensitivity_planner`, step 4).

:class:`PlanExecutionMixin` turns the current planned grasp into the env's action: the planned joint angles plus
the torques of the contact forces through the servo set-points ``theta_cmd = theta_plan + (J^T f + g(q)) / kp``
(seed 003, eq. 9.27), with ``f`` the plan's own forces (``force_method="plan"``) or those seed 000's torque QP /
seed 003's LP (:class:`dexgym.grasp.ForceOptimizer`) finds at the contacts the pads feel; a PD on the planned
angles in torque mode; for a synergy hand the planner's ``qbar + P^T sigma``. It is a mixin of
:class:`~dexgym.experts.sensitivity_planner.SensitivityPlannerExpert`, whose planner (``holding``, ``nlp``,
``sol``) and hand model it reads.
"""

from __future__ import annotations

import numpy as np

from dexgym.experts.perception import tactile_contacts
from dexgym.grasp import ForceOptimizer, contact_frames, contact_hand_jacobian, grasp_matrix


class PlanExecutionMixin:
    """The action realising the planned grasp (see the module docstring)."""

    def _optimizer(self, n: int) -> ForceOptimizer:
        n_act = len(self.holding.current.actuators)
        if (n, n_act) not in self._optimizers:
            self._optimizers[(n, n_act)] = ForceOptimizer(n, n_act, 8, self.force_method)
        return self._optimizers[(n, n_act)]

    def _command(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, str]:
        """The action realising the current planned grasp (see the module docstring, step 4)."""
        nlp, u = self.nlp, self.unwrapped
        det = nlp.details(self.sol.x, self.sol.p)
        theta_plan = self.holding.theta()
        q = np.asarray(obs["joint_pos"], dtype=float)
        g_act = self.C.T @ self.dyn.gravity_torques(q)
        status = "plan"
        if self.synergy is not None:
            from dexgym.hands.synergy import synergy_actuation

            full = synergy_actuation(self.hand)
            refs = full.mean + full.matrix.T @ nlp.split(self.sol.x)["sigma"]
            tau = g_act + self.holding.whole(det["tau"], np.zeros(self.hand.n_actuators))
            ctrl = self.holding.whole(det["theta_cmd"], refs) + g_act / self.kp
        else:
            if self.force_method == "plan":
                tau_c = det["tau"]
            else:
                tau_c, status = self._force_torques(obs, q, det)
            tau = g_act + self.holding.whole(tau_c, np.zeros(self.hand.n_actuators))
            ctrl = theta_plan + tau / self.kp  # seed 003, eq. 9.27
        if self.control == "torque":
            theta = self._c_pinv @ q
            theta_dot = self._c_pinv @ np.asarray(obs["joint_vel"], dtype=float)
            ctrl = tau + self.kp * (theta_plan - theta) - 2.0 * np.sqrt(self.kp * 2e-3) * theta_dot
        return u.ctrl_to_action(ctrl).clip(-1.0, 1.0), status

    def _force_torques(
        self, obs: dict[str, np.ndarray], q: np.ndarray, det: dict[str, np.ndarray]
    ) -> tuple[np.ndarray, str]:
        """Holding fingers' joint torques of the contact forces the force optimiser finds at the felt contacts.

        ``qp``: seed 000's torque QP with the offset ``tau_u = -J^T f_plan``: the forces whose torques are nearest
        the plan's that carry the object's weight inside the friction pyramids (``mu_safety * mu``); ``lp``: seed
        003's LP (least total normal force, every planned normal force kept as a floor). Infeasible, or too few
        felt contacts: the plan's own forces.
        """
        hs = self.holding.current
        tc = tactile_contacts(self.kin, q, np.eye(4), obs["tactile_centroid"], obs["tactile_total"], 0.05)
        mine = np.isin(tc.fingers, hs.fingers)
        if mine.sum() < 2 or 0 not in tc.fingers.tolist():
            return det["tau"], "plan_forces"
        fingers = tc.fingers[mine]
        local = np.searchsorted(hs.fingers, fingers)
        points, normals = tc.points[mine], tc.normals[mine]
        frames = contact_frames(normals)
        measured = self.measured_pose(obs)
        centre = measured[0] if measured is not None else self.nlp.pose_of(self.sol.p)[:3]
        G = grasp_matrix(points, frames, centre)
        pts = np.zeros((len(self.hand.fingers), 3))
        pts[fingers] = points
        jacp, _ = self.kin.fingertip_jacobians(q, None, pts)
        J = contact_hand_jacobian(jacp[fingers], frames, coupling=self.C)[:, hs.actuators]
        w = np.zeros(6)
        w[:3] = self.load_safety * self.obj.total_mass_kg * self.gravity_palm
        lim = self.tau_max[hs.actuators] * (1.0 - self.torque_margin)
        mu = self.mu_safety * self.obj.friction
        # the planned forces (palm frame) expressed in the felt contacts' frames
        f_plan = self.nlp.split(self.sol.x)["f"]
        world = np.einsum("nk,nkj->nj", f_plan, np.stack([det["normals"], *self._tangents(det)], axis=1))
        f_ref = np.einsum("nij,nj->ni", frames, world[local]).reshape(-1)
        opt = self._optimizer(len(fingers))
        if self.force_method == "qp":
            sol = opt.solve(G, J, w, mu, 2.0 * lim, tau_offset=-J.T @ f_ref)
            f0 = 0.0
        else:
            f0 = np.zeros(3 * len(fingers))
            f0[0::3] = np.maximum(f_ref[0::3], 0.0)
            sol = opt.solve(G, J, w + G @ f0, mu, lim, tau_offset=J.T @ f0)
        if not sol.feasible:
            return det["tau"], "plan_forces"
        f = sol.forces.reshape(-1) + f0
        return np.clip(J.T @ f, -lim, lim), self.force_method

    def _tangents(self, det: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The planned contacts' tangents (palm frame), as the NLP's contact frames have them."""
        rot = det["rot"]
        u = self.nlp.split(self.sol.x)["u"]
        t1 = np.stack([rot @ self.nlp.surface.tangent1(u[i], i) for i in range(len(u))])
        t2 = np.cross(det["normals"], t1)
        return t1, t2
