"""Friction from touch: a grip-release probe to incipient slip, and the friction margin of a two-finger grasp.

Seed 004 does not identify the friction coefficient: its friction stop uses an assumed minimum (mu = 0.4,
"below the real one", sections 2.1 and 4.2) in the two-force model of a grasp -- the contact forces lie on
the line C_1 C_2, so contact i is safe while ``|beta_i| < atan(mu)``. This module replaces the assumption by
a measurement and keeps the weight of the object in the margin.

**The probe** (:class:`GripReleaseProbe`, after Johansson and Westling's grip-load coordination: a grip is
set a safety margin above the slip ratio found by letting it slip). From the blind grasp the fingers hold
their pose and only open, so the load each pad carries (its share of the object's weight plus the
squeeze's tangential part) stays while the normal force falls, and the tangential/normal ratio of each pad
rises. Each step lowers the grip by the factor ``1 / (1 + ratio_step)``: under sticking ``r = a + b / F``
(``a`` the squeeze's share, ``0 <= a <= r``), so the ratio rises by at most that fraction a step and at
the onset the load exceeds what friction holds by at most that fraction. The probe ends at

* the first step with a slip speed above ``slip_speed_m_s`` at a pad: incipient slip; the estimate is the
  largest ratio seen, under Coulomb friction mu of the slipping contact;
* a ratio of ``ratio_cap`` without slip: mu is at least that (``bounded``); the cap keeps the probe from
  slipping objects whose friction is ample for the task (a slip turns the object by an amount touch does
  not see, up to a degree on a corner contact);
* a grip below ``min_force_n`` or ``max_steps`` steps without slip: a lower bound too.

**The margin** (:func:`force_angles`, :func:`predicted_force_angles`). The measured force angle of a
contact, ``psi_i = atan2(t_i, n_i)`` (counter-clockwise from the inward normal, as beta_i), is beta_i plus
the tilt that carrying the weight adds. A move that changes beta_i to ``beta_i'`` keeps that share:
``psi_i' = beta_i' + (psi_i - beta_i)``; the move is safe while ``|tan psi_i'| < mu_est / safety_factor``.
(With the paper's ``|beta_i| < atan(mu)`` a 144 g box at mu = 0.3 slips at beta = 8.8 deg, not 16.7.)
The prediction keeps the contacts fixed on the pads; what it misses (rolling, the weight's share shifting) is
bounded by the last iteration's own change of beta_i or psi_i less the growth of |psi_i| the move itself
predicts (a move predicted to lower |psi_i| keeps the whole change), the change of psi_i counted up to
``psi_drift_cap_rad`` (3 deg): between two control steps the solver's force on a contact patch of several
points jitters by much more while the object does not move (random object 76 turned to -10 deg: a pad's
measured tangential force flips between -1.7 and +0.7 N, psi between -24 and +12 deg within four steps, while
beta stays at 2 deg and nothing slips), and an uncapped margin stopped such runs on friction with their contacts
far inside their cones (``benchmarks/tactile_two_finger.py``).

What a real SDH2 pad would not give: the tangential force ``t_i`` (its texels measure pressure only; a
3-axis skin such as uSkin, seed 004's reference [45], does) and the slip speed at the contact (a real pad
senses slip onset from the vibration of its signal; the simulated texels do not carry it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dexgym.sdh2.hand import DEG


def force_angles(normal_n: np.ndarray, shear_n: np.ndarray) -> np.ndarray:
    """Per contact the angle psi (rad) from the inward normal to the contact force, counter-clockwise."""
    return np.arctan2(np.asarray(shear_n, dtype=float), np.maximum(np.asarray(normal_n, dtype=float), 1e-12))


def predicted_force_angles(psi: np.ndarray, beta: np.ndarray, beta_next: np.ndarray) -> np.ndarray:
    """Force angles (rad) after a move that takes the contact angles from ``beta`` to ``beta_next``.

    ``psi - beta`` is the tilt of each contact force off the line C_1 C_2 (the object's weight and any
    estimation bias of beta); it is kept, the line part follows beta (seed 004, eqs. 12-13).
    """
    return np.asarray(beta_next, dtype=float) + (np.asarray(psi, dtype=float) - np.asarray(beta, dtype=float))


def friction_ratio(normal_n: np.ndarray, shear_n: np.ndarray, min_normal_n: float = 0.05) -> float:
    """The largest ``|t_i| / n_i`` over the pads that press with at least ``min_normal_n`` (0 if none)."""
    n = np.asarray(normal_n, dtype=float)
    t = np.abs(np.asarray(shear_n, dtype=float))
    ok = n >= min_normal_n
    return float(np.max(t[ok] / n[ok])) if ok.any() else 0.0


@dataclass
class GripReleaseProbe:
    """Estimate the friction coefficient by releasing the grip to incipient slip (see the module docstring).

    Args:
        ratio_step: largest relative rise of the tangential/normal ratio per release step (sets the pace).
        min_force_n: the grip (N, mean pad normal force) below which the probe stops without slip.
        ratio_cap: stop, without slip, once the ratio reaches this (the estimate is then ``>= ratio_cap``).
        slip_speed_m_s: a pad slip speed above this marks the onset of slip (m/s).
        max_steps: release steps at most.

    Attributes (after :meth:`update` returned None): ``mu`` the estimate, ``bounded`` whether it is only a
    lower bound (no slip), ``onset_force_n`` the grip at the onset, ``steps`` the release steps, ``history``
    ``(grip, ratio, slip speed)`` per step.
    """

    ratio_step: float = 0.05
    min_force_n: float = 0.15
    ratio_cap: float = 0.75
    slip_speed_m_s: float = 1e-3
    max_steps: int = 80
    mu: float = 0.0
    bounded: bool = True
    onset_force_n: float = math.nan
    steps: int = 0
    done: bool = False
    history: list[tuple[float, float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        checks = {
            "ratio_step": self.ratio_step > 0,
            "min_force_n": self.min_force_n > 0,
            "ratio_cap": self.ratio_cap > 0,
            "slip_speed_m_s": self.slip_speed_m_s > 0,
            "max_steps": self.max_steps >= 1,
        }
        for key, ok in checks.items():
            value = getattr(self, key)
            if not (ok and np.isfinite(value)):
                raise ValueError(f"GripReleaseProbe: {key}={value!r} must be positive")

    def reset(self) -> None:
        self.mu, self.bounded, self.onset_force_n, self.steps, self.done = 0.0, True, math.nan, 0, False
        self.history = []

    def update(self, normal_n: np.ndarray, shear_n: np.ndarray, slip_speed_m_s: np.ndarray) -> float | None:
        """Feed one measurement; returns the grip (N) to command next, or None once the probe is over.

        Args:
            normal_n: (2,) normal force of each pad on the object (N).
            shear_n: (2,) signed tangential force of each pad (N).
            slip_speed_m_s: (2,) slip speed of the object over each pad (m/s).
        """
        if self.done:
            return None
        n = np.asarray(normal_n, dtype=float)
        grip = float(n.mean())
        ratio = friction_ratio(n, shear_n)
        slip = float(np.max(np.asarray(slip_speed_m_s, dtype=float)))
        self.history.append((grip, ratio, slip))
        self.mu = max(self.mu, ratio)
        if slip > self.slip_speed_m_s:  # incipient slip: the slipping contact sits on its cone
            self.done, self.bounded, self.onset_force_n = True, False, grip
            return None
        if grip < self.min_force_n or ratio >= self.ratio_cap or self.steps >= self.max_steps:
            self.done = True
            return None
        self.steps += 1
        return grip / (1.0 + self.ratio_step)


#: a pad's reading as the friction stop takes it: (normal (2,), signed shear (2,), slip speed (2,)), N and m/s
Reading = tuple[np.ndarray, np.ndarray, np.ndarray]


class FrictionStop:
    """The friction stop of a two-finger grasp (seed 004, step 6): whether a move keeps the contacts in their cones.

    With ``mu_assumed`` (the paper): a predicted contact angle |beta_i| must stay below ``atan(mu_assumed)`` (the
    two-force model). With a measured ``mu_estimate`` and a reading: the predicted force angle
    (:func:`predicted_force_angles`) plus the last iteration's own change must stay below
    ``atan(mu_estimate / safety_factor)``. Before any estimate, the paper's ``paper_mu``.

    Args:
        mu_assumed: the paper's assumed coefficient, or None to use :attr:`mu_estimate` (set by the owner).
        safety_factor: the estimate is divided by this (>= 1).
        allow_recovery: a ``recovering`` move (mostly a grasp-quality step) may start beyond the limit if it is
            predicted to lower |beta| and the contact is not already at its cone.
        paper_mu: the coefficient used before an estimate exists.
        psi_drift_cap_rad: the most the last iteration's change of a measured force angle adds to the margin
            (rad; the module docstring).
        cone_margin_rad: a contact whose measured force angle is within this of ``atan(mu_estimate)`` (the
            cone itself, not the safety limit) is at its cone: no move starts from there, a recovery included.
    """

    def __init__(
        self,
        mu_assumed: float | None,
        safety_factor: float,
        allow_recovery: bool,
        paper_mu: float,
        psi_drift_cap_rad: float = 3.0 * DEG,
        cone_margin_rad: float = 1.0 * DEG,
    ) -> None:
        self.mu_assumed, self.safety_factor = mu_assumed, float(safety_factor)
        self.allow_recovery, self.paper_mu = bool(allow_recovery), float(paper_mu)
        if not (np.isfinite(psi_drift_cap_rad) and psi_drift_cap_rad >= 0):
            raise ValueError(f"psi_drift_cap_rad={psi_drift_cap_rad!r} must be a finite angle >= 0 (rad)")
        self.psi_drift_cap_rad = float(psi_drift_cap_rad)
        if not (np.isfinite(cone_margin_rad) and cone_margin_rad >= 0):
            raise ValueError(f"cone_margin_rad={cone_margin_rad!r} must be a finite angle >= 0 (rad)")
        self.cone_margin_rad = float(cone_margin_rad)
        self.mu_estimate: float | None = None
        self.reset_run()

    def reset_run(self) -> None:
        """Forget the last iteration (a new manipulation run)."""
        self._beta_prev: np.ndarray | None = None
        self._psi_prev: np.ndarray | None = None

    @property
    def limit(self) -> float:
        """The coefficient the stop uses: ``mu_assumed``, or the estimate / ``safety_factor``."""
        if self.mu_assumed is not None:
            return self.mu_assumed
        if self.mu_estimate is None:
            return self.paper_mu
        return self.mu_estimate / self.safety_factor

    def measures_force_angles(self, reading: Reading | None) -> bool:
        """Whether the stop uses the measured force angles (the estimate) or beta (the paper)."""
        return self.mu_assumed is None and reading is not None and self.mu_estimate is not None

    def past_limit(self, beta: np.ndarray, reading: Reading | None) -> np.ndarray:
        """(2,) bool: contacts already at or past the limit (force angle, or beta for the paper)."""
        angle = force_angles(reading[0], reading[1]) if self.measures_force_angles(reading) else beta
        return np.abs(angle) >= math.atan(self.limit)

    def violated(
        self, beta: np.ndarray, beta_next: np.ndarray, reading: Reading | None, diag: dict, recovering: bool = False
    ) -> bool:
        """Whether the move from contact angles ``beta`` to ``beta_next`` (rad) leaves the friction cones.

        ``recovering``: the move is mostly a ``gq`` step (designed to lower |beta|), so with ``allow_recovery``
        it may start outside the safety limit if it is predicted to move inwards.

        With the estimate: the predicted force angle (the measured one moved by the predicted change of
        beta) must stay below ``atan(mu_est / safety_factor)``. The prediction keeps the contacts fixed
        on the pads; where they roll, beta changes faster than predicted, so the change observed over
        the last iteration (of psi at most ``psi_drift_cap_rad``: the solver's jitter is not a drift), less
        the growth of |psi| the move itself predicts, is added as a margin. A move back towards the cone's
        axis is allowed (``allow_recovery``) when beta is predicted to shrink. No move starts from a
        contact at its cone (within ``cone_margin_rad`` of ``atan(mu_estimate)``): there the prediction's
        error is the slip itself (random object 73: a recovery from 36.6 deg, predicted to end at 32.4,
        slipped at 38.7).
        ``diag["psi_next"]`` gets the predicted angles.
        """
        alpha = math.atan(self.limit)
        beyond = self.past_limit(beta, reading)
        if self.measures_force_angles(reading):
            psi = force_angles(reading[0], reading[1])
            nxt = predicted_force_angles(psi, beta, beta_next)
            prev = self._beta_prev if self._beta_prev is not None else beta
            psi_prev = self._psi_prev if self._psi_prev is not None else psi
            # the model moves psi with beta; the last iteration's own change bounds what it misses
            # (contacts rolling, the weight's share shifting as the object turns)
            drift = np.maximum(np.abs(beta - prev), np.minimum(np.abs(psi - psi_prev), self.psi_drift_cap_rad))
            # the drift is what the prediction may miss beyond its own growth of |psi|; a move predicted to
            # lower |psi| keeps the whole drift (random object 96: a blend predicted to take psi from -27.0
            # to -25.6 deg, while beta had just grown by 8.8, went to -38.7 and slipped)
            margin = np.maximum(drift - np.maximum(np.abs(nxt) - np.abs(psi), 0.0), 0.0)
            at_cone = np.abs(psi) >= math.atan(self.mu_estimate) - self.cone_margin_rad
        else:  # the paper's two-force model: the contact forces lie on the line C_1 C_2
            nxt = beta_next
            margin, at_cone = np.zeros(2), np.zeros(2, dtype=bool)
        diag["psi_next"] = nxt.copy()
        outside = np.abs(nxt) + margin >= alpha
        if self.allow_recovery and recovering:  # a grasp-quality move back towards the cone's axis
            outside &= np.abs(beta_next) > np.abs(beta) - 1e-9
        elif self.mu_assumed is None:
            outside |= beyond  # already past the limit: only a recovery may move
        return bool((outside | at_cone).any())

    def remember(self, beta: np.ndarray, reading: Reading | None) -> None:
        """Keep this iteration's contact and force angles (the next iteration's margin)."""
        self._beta_prev = beta.copy()
        self._psi_prev = None if reading is None else force_angles(reading[0], reading[1])
