"""Slip detection by comparing the network's predicted grasp force with the pads' measurements (seed 001, section 6).

The network was trained with the object on its base, where the fingertips carry no weight: from the
actuator torque T alone it predicts the normal forces ``F_n,i(T)`` the tendon presses with. When the
object's weight acts, the pads' tangential channel measures the friction forces ``f_t,i`` that carry
it. Coulomb's law bounds each by ``mu F_n,i`` (eq. 1); the rigid object slips when every fingertip
slides, i.e. when the summed tangential load reaches the summed friction the predicted grip can give::

    u(t) = sum_i |f_t,i(t)| / (mu sum_i F_n,i(T(t)))  >=  kappa

(one fingertip at its cone while others stick is a local slide, not a slip of the object: a finger-wise
test would raise false alarms). ``u`` is averaged over the last ``smooth_samples`` samples (30 ms at
100 Hz by default: the pads' noise) and an alarm needs ``u >= kappa`` for ``min_samples`` samples in a row.
``kappa`` is chosen on calibration lifts (:func:`calibrate_threshold`) and the rates are measured on
held-out ones (:func:`detection_rates`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dexgym.tendon.experiment import LiftTrial


@dataclass
class SlipDetector:
    """Friction-utilisation slip detector (see the module docstring).

    Attributes:
        predict_normal: maps actuator torques (n,) to predicted normal forces (n, n_fingers) (N), e.g.
            a trained :class:`~dexgym.tendon.network.ForceNet`'s ``predict``.
        mu: the friction coefficient at the fingertips.
        kappa: utilisation threshold.
        min_samples: consecutive samples above ``kappa`` that raise the alarm.
        min_grip_n: below this predicted summed normal force the grasp is taken as open (no alarm).
        smooth_samples: trailing samples ``u`` is averaged over before the threshold (1: none).
    """

    predict_normal: Callable[[np.ndarray], np.ndarray]
    mu: float
    kappa: float = 1.0
    min_samples: int = 1
    min_grip_n: float = 0.2
    smooth_samples: int = 3

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mu) and self.mu > 0):
            raise ValueError(f"mu={self.mu!r} must be a positive friction coefficient")
        if not (np.isfinite(self.kappa) and self.kappa > 0):
            raise ValueError(f"kappa={self.kappa!r} must be positive")
        for key in ("min_samples", "smooth_samples"):
            value = getattr(self, key)
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"{key}={value!r} must be a positive integer")

    def utilisation(self, torque_nm: np.ndarray, tangential_n: np.ndarray) -> np.ndarray:
        """``u(t)`` per sample: summed measured tangential force over the friction of the predicted grip."""
        torque = np.asarray(torque_nm, dtype=float).ravel()
        ft = np.linalg.norm(np.asarray(tangential_n, dtype=float), axis=-1).sum(axis=-1)
        grip = np.maximum(np.asarray(self.predict_normal(torque), dtype=float), 0.0).sum(axis=-1)
        return np.where(grip > self.min_grip_n, ft / (self.mu * np.maximum(grip, 1e-12)), 0.0)

    def alarms(self, torque_nm: np.ndarray, tangential_n: np.ndarray, kappa: float | None = None) -> np.ndarray:
        """Per sample, whether the alarm is raised (``u >= kappa`` for ``min_samples`` samples in a row).

        With ``smooth_samples`` > 1, ``u`` is first averaged over that many trailing samples (causal).
        """
        u = self.utilisation(torque_nm, tangential_n)
        if self.smooth_samples > 1:
            c = np.concatenate([[0.0], np.cumsum(u)])
            k = np.arange(1, len(u) + 1)
            lo = np.maximum(0, k - self.smooth_samples)
            u = (c[k] - c[lo]) / (k - lo)
        above = u >= (self.kappa if kappa is None else kappa)
        run = np.zeros(len(above), dtype=int)
        count = 0
        for k, a in enumerate(above):
            count = count + 1 if a else 0
            run[k] = count
        return run >= self.min_samples

    def first_alarm(self, trial: LiftTrial, kappa: float | None = None) -> int:
        """Index of the first alarm after the base began to drop, or -1."""
        r = trial.release_index
        hit = np.nonzero(self.alarms(trial.torque_nm[r:], trial.tangential_n[r:], kappa))[0]
        return int(hit[0]) + r if hit.size else -1


def detection_rates(detector: SlipDetector, trials: Sequence[LiftTrial], kappa: float | None = None) -> dict:
    """True and false positive rates over lifts, and how early the alarms come.

    Returns a dict: ``tpr`` (alarms among lifts that slipped), ``fpr`` (alarms among lifts that held),
    ``n_slipped``, ``n_held``, and for detected slips the median ``lead_s`` -- time from the alarm to the
    moment the object had moved ``slip_distance_m`` (positive: warned before) -- and ``delay_s`` from the
    slip's onset (the object first moving 1 mm) to the alarm.
    """
    slipped = [t for t in trials if t.slipped]
    held = [t for t in trials if not t.slipped]
    leads, delays = [], []
    hits = 0
    for t in slipped:
        k = detector.first_alarm(t, kappa)
        if k < 0:
            continue
        hits += 1
        r = t.release_index
        disp = t.displacement_m[r:]
        far = disp > t.slip_distance_m
        moved = r + int(np.argmax(far)) if far.any() else len(t.time_s) - 1
        onset = r + int(np.argmax(disp > 0.001)) if (disp > 0.001).any() else moved
        leads.append(float(t.time_s[moved] - t.time_s[k]))
        delays.append(float(t.time_s[k] - t.time_s[onset]))
    false = sum(detector.first_alarm(t, kappa) >= 0 for t in held)
    return {
        "tpr": hits / len(slipped) if slipped else float("nan"),
        "fpr": false / len(held) if held else float("nan"),
        "n_slipped": len(slipped),
        "n_held": len(held),
        "lead_s": float(np.median(leads)) if leads else float("nan"),
        "delay_s": float(np.median(delays)) if delays else float("nan"),
    }


def calibrate_threshold(
    detector: SlipDetector, trials: Sequence[LiftTrial], candidates: np.ndarray | None = None
) -> tuple[float, dict]:
    """The ``kappa`` that maximises TPR - FPR on calibration lifts (mid-point of the best interval)."""
    if not trials:
        raise ValueError("calibrate_threshold needs at least one lift")
    grid = np.round(np.arange(0.80, 1.0501, 0.0025), 4) if candidates is None else np.asarray(candidates, dtype=float)
    scores = []
    for kappa in grid:
        rates = detection_rates(detector, trials, float(kappa))
        tpr = 0.0 if np.isnan(rates["tpr"]) else rates["tpr"]
        fpr = 0.0 if np.isnan(rates["fpr"]) else rates["fpr"]
        scores.append(tpr - fpr)
    scores = np.array(scores)
    best = np.nonzero(scores >= scores.max() - 1e-12)[0]
    kappa = float(grid[best[len(best) // 2]])
    return kappa, detection_rates(detector, trials, kappa)
