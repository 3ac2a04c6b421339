"""The phases of :class:`~dexgym.experts.tactile_two_finger.TactileTwoFingerExpert` before its manipulation runs.

:class:`GraspPhases` (a mixin of the expert: its methods read and write the expert's state) holds seed 004's
blind grasp (Algorithm 1, lines 2-4), the friction probe that measures mu instead of assuming it (step 1b of
the expert's docstring, :class:`dexgym.sdh2.friction.GripReleaseProbe`) and the regrip that brings the mean
pad force back to F_d after it (eq. 4); also the moves they share: holding the contacts where they are while
their distance changes (eqs. 3 and 5 without a strategy) and the orientation estimate (section 3.3.2).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexgym.experts.two_finger_steps import distance_step, rotation_increment
from dexgym.sdh2.hand import DEG

#: seed 004's assumed friction coefficient (section 4.2), used when the pads give no tangential reading
PAPER_MU = 0.4


class GraspPhases:
    """Mixin of :class:`~dexgym.experts.tactile_two_finger.TactileTwoFingerExpert`: the blind grasp, the friction
    probe and the regrip (steps 1 and 1b of its docstring), then the start of the manipulation."""

    def _blind_grasp_step(
        self,
        f_k: float,
        touching: np.ndarray,
        reading: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        goal: np.ndarray,
    ) -> None:
        """Step 1: close along the predefined path until F_k reaches the grasp force, then probe or manipulate."""
        if f_k >= self.grasp_fraction * self.grip_force_n and touching.all():
            self.gamma, self._prev = 0.0, None
            if self.mu_assumed is not None:
                self._start_manipulation(goal)
            elif reading is None:  # no tangential reading: the paper's assumption, said so
                self.friction_source = f"assumed mu = {PAPER_MU} (no shear reading in info)"
                self._start_manipulation(goal)
            else:
                self.phase = "probe"
                self.probe.reset()
                self._q_pre_probe = self._q_cmd.copy()
        else:  # Algorithm 1, lines 2-4: close the fingers along the predefined path
            step = (0.05 if touching.any() else 1.0) * DEG
            self._q_cmd = np.clip(self._q_cmd + step * self.closing, self.q_min, self.q_max)

    def _regrip_step(
        self,
        q: np.ndarray,
        s: np.ndarray,
        comp: np.ndarray,
        forces: np.ndarray,
        f_k: float,
        touching: np.ndarray,
        saturated: np.ndarray,
        goal: np.ndarray,
    ) -> None:
        """After the probe: eq. 4 until F_k is within 10 % of F_d (at least 3 steps, at most 20), then manipulate.

        The first steps only wait: the probe's last release and the return to its start command take a few
        control steps to reach the pads, so a reading within 10 % at once is the grip before it (an object
        whose probe slipped at its first step was then manipulated at a third of F_d, and slipped).
        """
        self._regrip_steps += 1
        back = abs(f_k - self.grip_force_n) <= 0.1 * self.grip_force_n and touching.all() and self._regrip_steps > 2
        if back or self._regrip_steps > 20:
            self._start_manipulation(goal)
        elif touching.all() and self._regrip_steps > 2:  # not back at F_d yet: eq. 4
            self._hold(q, s, comp, forces, distance_step(f_k - self.grip_force_n, self.lam), saturated)

    def _start_manipulation(self, goal: np.ndarray) -> None:
        self.phase = "manipulate"
        self._begin_run(self._strategy_from_goal(goal), goal)
        self.gamma_i = self.gamma

    def _track(self, q: np.ndarray, s: np.ndarray, comp: np.ndarray) -> None:
        """Orientation estimate (section 3.3.2, exact no-slip form) from the last measured state to this one; while
        manipulating, the contacts' rolling radii too (:mod:`dexgym.experts.two_finger_rolling`)."""
        if self._prev is not None:
            self.gamma += rotation_increment(self.planar, *self._prev, q, s, comp, self.substeps)
            if self.rolling is not None and self.phase == "manipulate":
                q0, s0, comp0 = self._prev
                self.rolling.update(self.planar, q0, s0, comp0, q, s)
        self._prev = (q.copy(), s.copy(), comp.copy())

    def _hold(
        self, q: np.ndarray, s: np.ndarray, comp: np.ndarray, forces: np.ndarray, dd: float, saturated: np.ndarray
    ) -> None:
        """Keep the contacts where they are and change their distance by ``dd`` (m) (eqs. 3 and 5, no strategy)."""
        c, _ = self.planar.contacts(q, s, comp)
        r = 0.5 * (c[0] + c[1])
        delta = c - r
        d_k = float(np.linalg.norm(c[1] - c[0]))
        delta /= np.maximum(np.linalg.norm(delta, axis=1, keepdims=True), 1e-12)
        if dd < 0 and saturated.any():
            dd = 0.0
        dd = float(np.clip(dd, -self.max_dd, self.max_dd))
        q_next = self.planar.ik(r + 0.5 * (d_k + dd) * delta, s, q, comp)
        if q_next is not None:
            self._q_cmd = q_next

    def _probe_step(
        self,
        q: np.ndarray,
        s: np.ndarray,
        comp: np.ndarray,
        forces: np.ndarray,
        touching: np.ndarray,
        reading: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        goal: np.ndarray,
        diag: dict[str, Any],
    ) -> None:
        """Step 1b: release the grip towards the probe's next target, or end the probe (see the class doc)."""
        target = None
        if reading is not None and touching.all():
            normal, shear, slip = reading
            target = self.probe.update(normal, shear, slip)
            diag["probe_ratio"] = self.probe.history[-1][1] if self.probe.history else 0.0
        if target is None:  # onset of slip, a bound reached, or the reading/contact lost: measure, then regrip
            self.probe.done = True
            self.friction.mu_estimate = max(self.probe.mu, 1e-3)
            self.friction_source = "lower bound (no slip in the probe)" if self.probe.bounded else "probe"
            self.phase = "regrip"
            self._regrip_steps = 0
            self._q_cmd = self._q_pre_probe.copy()  # the probe only opened the grip: its start holds F_d
            if not self.probe.bounded and touching.all():
                # it slipped: squeeze harder at once -- an object sliding where the pads diverge loses grip
                # as it slides (the pinch's pads converge upwards); eq. 4 lowers the excess afterwards
                c, _ = self.planar.contacts(q, s, comp)
                r = 0.5 * (c[0] + c[1])
                delta = (c - r) / np.maximum(np.linalg.norm(c - r, axis=1, keepdims=True), 1e-12)
                d_k = float(np.linalg.norm(c[1] - c[0]))
                closer = self.planar.ik(r + 0.5 * (d_k - self.max_dd) * delta, s, q, comp)
                if closer is not None:
                    self._q_cmd = self._q_cmd + (closer - q)
            return
        grip = float(np.mean(reading[0]))
        # open by the pads' compression change: each pad decompresses by dd/2 (the hand's own pad stiffness)
        self._hold(q, s, comp, forces, 2.0 * (grip - target) / self.pad_stiffness, np.zeros(2, dtype=bool))
