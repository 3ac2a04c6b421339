"""The load ``robust_grasp`` plans for and the grip it adds (:mod:`dexgym.experts.robust_grasp`, step 2).

:class:`LoadAndGripMixin` holds what sets the LP's load and the squeeze on top of it:

* the load scale from the weight the grasp is measured to carry (``track_load``; motor torques, least squares);
* the object in the hand weighed (``mass_estimate_s``): the impedance's steady push along gravity integrated into
  the load's mass while the hold is young;
* the object impedance (seed 002, eq. 4.2's ``K_p dp``): the force pulling the object back to where the hold
  began, its reference optionally following the object (``object_reference_s``);
* the squeeze share without a grip target, raised for a moment after a pose change, and the rate
  (:attr:`~LoadAndGripMixin.release_rate`) at which the planned grip may fall.

It is a mixin of :class:`~dexgym.experts.robust_grasp.RobustGraspExpert`, which owns the options and the
per-episode state it moves (``load_scale``, ``mass_scale``, ``_hold_centre``, ``_last_gravity``, ...).
"""

from __future__ import annotations

import numpy as np

from dexgym.experts.perception import TactileContacts


class LoadAndGripMixin:
    """The LP's load and the grip on top of it (see the module docstring)."""

    #: share by which the planned grip (half the summed normal forces) may fall in a control step
    release_rate = 0.15
    #: after the hand's gravity turns by more than ``turn_threshold_rad`` in a step (a pose change), the squeeze
    #: share rises by ``transient_squeeze`` (an option) and decays back with time constant ``transient_s``
    transient_s = 0.15
    turn_threshold_rad = np.deg2rad(2.0)

    def _weight_scale(self, G: np.ndarray, J: np.ndarray, g_act: np.ndarray, w: np.ndarray, obs: dict) -> None:
        """Update the load scale from the weight the grasp carries along gravity (motor torques, least squares)."""
        q, theta, theta_dot = self.actuated_state(obs)
        tau_m = self.motor_torques(theta, theta_dot)
        norm = float(np.linalg.norm(w[:3]))
        if tau_m is None or norm == 0 or self.theta_ref is None:
            return
        f_est = np.linalg.lstsq(J.T, tau_m - g_act, rcond=None)[0]
        along = float(-(G @ f_est)[:3] @ w[:3]) / norm**2
        self.load_scale = float(np.clip(0.8 * self.load_scale + 0.2 * along, 0.7, 1.5))

    def _estimate_mass(self, restoring_n: np.ndarray, g: np.ndarray) -> None:
        """Weigh the object in the hand (``mass_estimate_s``): while the hold is young, the impedance's push along
        gravity ``g`` (the hand's, m/s^2) -- what the load's weight lacks (N) -- is integrated into the mass,
        within 0.7-1.3 of the nominal."""
        t = self.unwrapped.time_s
        if self._hold_start_s is None:
            self._hold_start_s = t
        if self.mass_estimate_s is None or t - self._hold_start_s > self.mass_estimate_s:
            return
        g2 = float(g @ g)
        if g2 > 0:
            share = min(1.0, self.unwrapped.dt / self.mass_estimate_tau_s)
            missing_kg = float(restoring_n @ g) / g2
            self.mass_scale = float(np.clip(self.mass_scale + share * missing_kg / self.mass_nominal, 0.7, 1.3))

    def _restoring_force(self, obs: dict[str, np.ndarray], tc: TactileContacts) -> np.ndarray:
        """A force (world, N) the contacts add to pull the object back to where the hold began (from the observed
        object position, else the contacts' centroid: then only the drift relative to the fingers is seen)."""
        if "object_pos" in obs:
            centre = self.palm_pose[:3, :3] @ np.asarray(obs["object_pos"]) + self.palm_pose[:3, 3]
        else:
            centre = tc.points.mean(axis=0)
        if self._hold_centre is None:
            self._hold_centre = centre.copy()
        velocity = np.zeros(3) if self._last_centre is None else (centre - self._last_centre) / self.unwrapped.dt
        self._last_centre = centre
        force = self.hold_stiffness_n_per_m * (centre - self._hold_centre) + self.hold_damping_ns_per_m * velocity
        if self.object_reference_s is not None:  # the reference drifts after the object: a settled offset is let be
            share = min(1.0, self.unwrapped.dt / self.object_reference_s)
            self._hold_centre = self._hold_centre + share * (centre - self._hold_centre)
        return force

    def _squeeze_share(self) -> float:
        """The squeeze (share of the LP's grip) now: ``squeeze_fraction`` plus a transient after a pose change."""
        g = self.gravity_now()
        t = self.unwrapped.time_s
        last = getattr(self, "_last_gravity", None)
        if last is not None:
            c = float(g @ last) / max(float(np.linalg.norm(g) * np.linalg.norm(last)), 1e-12)
            if np.arccos(np.clip(c, -1.0, 1.0)) > self.turn_threshold_rad:
                self._turned_at = t
        self._last_gravity = g
        since = t - getattr(self, "_turned_at", -np.inf)
        return self.squeeze_fraction + self.transient_squeeze * float(np.exp(-since / self.transient_s))
