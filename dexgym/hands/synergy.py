"""The synergy-actuated DLR/HIT II (seed 002, chapter 3): servo references driven by n_s principal components.

Seed 002 collects grasp and manipulation joint data, extracts principal components and drives the hand
through ``q = qbar + P^T sigma`` (eq. 3.1, ``sigma`` in R^{n_s}, ``P`` the n_s components of largest
variance); four components explain over 85 % of the variance (tables 3-7, 3-9).

Here the data are the *servo references* (the actuated coordinates the 15 position servos are commanded)
of expert grasps and manipulations of the fully actuated ``dlr_hit2`` (``benchmarks/fit_synergies.py``:
the force experts ``grasp_qp``/``hold_qp`` and the ``sensitivity_planner``), one mixed set as the thesis's.
The synergies drive the references, not the joints themselves: the fingers reach their joint angles
through the servos' compliance where they touch (the *soft synergy* model), so a synergy hand can squeeze.
The fit ships as ``dexgym/hands/data/dlr_hit2_synergies.npz``: no data collection at run time.

**The hand.** :func:`synergy_hand` returns a :class:`SynergyHandModel`: the same mechanism, 15 servos, and an
*action transform* (see :mod:`dexgym.envs.base`) that every environment applies: the action is the n_s
normalised synergy coordinates,

* position control: ``sigma = sigma_mid + sigma_half * a``, servo targets ``qbar + P^T sigma`` (clamped to the
  joint ranges by the actuators' ``ctrlrange``); ``[sigma_low, sigma_high]`` spans the scores of the data
  (0.5 and 99.5 percentiles) widened by a quarter of their range on each side;
* torque control: motor torques ``P^T tau_sigma`` with ``tau_sigma = tau_sigma_max * a`` (virtual work through
  ``q = qbar + P^T sigma``); ``tau_sigma_max,k = min_i tau_max,i / |P_ki|`` over the joints a component moves
  (|P_ki| > 0.05): one synergy at full command saturates no motor.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from dexgym.hands.model import HandModel


@dataclass(frozen=True)
class SynergyActuation:
    """Servo set-points restricted to ``theta_cmd = mean + matrix^T sigma`` (seed 002, eq. 3.1).

    Attributes:
        mean: (n_a,) ``qbar``, actuated coordinates (rad).
        matrix: (n_s, n_a) ``P``, orthonormal rows (the principal components).
        sigma_low / sigma_high: (n_s,) bounds of ``sigma``.
    """

    mean: np.ndarray
    matrix: np.ndarray
    sigma_low: np.ndarray
    sigma_high: np.ndarray

    @property
    def n_synergies(self) -> int:
        return int(self.matrix.shape[0])


#: the shipped fit (relative to the ``dexgym.hands`` package)
DATA_FILE = "data/dlr_hit2_synergies.npz"
DEFAULT_N_SYNERGIES = 4


@dataclass(frozen=True)
class SynergyFit:
    """A principal-component fit of servo references (actuated coordinates, rad).

    Attributes:
        mean: (n_a,) ``qbar``.
        components: (n_a, n_a) principal directions, rows, by decreasing variance.
        explained_variance: (n_a,) variance along each (rad^2).
        score_low / score_high: (n_a,) 0.5 and 99.5 percentiles of the data's scores.
        n_samples: number of samples fitted.
        sources: {data source: samples}.
    """

    mean: np.ndarray
    components: np.ndarray
    explained_variance: np.ndarray
    score_low: np.ndarray
    score_high: np.ndarray
    n_samples: int
    sources: dict[str, int]

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        return self.explained_variance / self.explained_variance.sum()

    @property
    def cumulative_ratio(self) -> np.ndarray:
        """Cumulative explained variance: the columns of seed 002's tables 3-7 and 3-9."""
        return np.cumsum(self.explained_variance_ratio)

    def save(self, path: str | Path) -> None:
        np.savez(
            path,
            mean=self.mean,
            components=self.components,
            explained_variance=self.explained_variance,
            score_low=self.score_low,
            score_high=self.score_high,
            n_samples=np.array(self.n_samples),
            sources=np.array(json.dumps(self.sources)),
        )

    @classmethod
    def load(cls, path: str | Path | None = None) -> SynergyFit:
        """Load a fit (default: the shipped DLR/HIT II fit)."""
        if path is None:
            with resources.as_file(resources.files("dexgym.hands").joinpath(DATA_FILE)) as p:
                return cls.load(p)
        with np.load(path, allow_pickle=False) as d:
            return cls(
                mean=d["mean"].copy(),
                components=d["components"].copy(),
                explained_variance=d["explained_variance"].copy(),
                score_low=d["score_low"].copy(),
                score_high=d["score_high"].copy(),
                n_samples=int(d["n_samples"]),
                sources=json.loads(str(d["sources"])),
            )


def fit_synergies(samples: np.ndarray, sources: dict[str, int] | None = None) -> SynergyFit:
    """Principal component analysis of (n, n_a) servo references (seed 002, section 3.4).

    The eigenvectors of the sample covariance, by decreasing eigenvalue; each is signed so that its
    largest-magnitude entry is positive (a deterministic choice).
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim != 2 or x.shape[0] < x.shape[1] + 1:
        raise ValueError(f"samples must be (n, n_a) with n > n_a, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples contain NaN or infinite values")
    mean = x.mean(axis=0)
    centred = x - mean
    cov = centred.T @ centred / (len(x) - 1)
    values, vectors = np.linalg.eigh(cov)
    order = np.argsort(values)[::-1]
    values, vectors = np.maximum(values[order], 0.0), vectors[:, order].T
    signs = np.sign(vectors[np.arange(len(vectors)), np.argmax(np.abs(vectors), axis=1)])
    vectors *= signs[:, None]
    scores = centred @ vectors.T
    return SynergyFit(
        mean=mean,
        components=vectors,
        explained_variance=values,
        score_low=np.percentile(scores, 0.5, axis=0),
        score_high=np.percentile(scores, 99.5, axis=0),
        n_samples=len(x),
        sources=dict(sources or {}),
    )


@dataclass(frozen=True)
class SynergyHandModel(HandModel):
    """A hand whose action is ``n_s`` synergy coordinates (see the module docstring).

    Attributes:
        synergy_mean: (n_a,) ``qbar`` (rad).
        synergy_matrix: (n_s, n_a) ``P``, orthonormal rows.
        synergy_low / synergy_high: (n_s,) bounds of ``sigma``.
    """

    synergy_mean: tuple[float, ...] = ()
    synergy_matrix: tuple[tuple[float, ...], ...] = ()
    synergy_low: tuple[float, ...] = ()
    synergy_high: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        p = np.asarray(self.synergy_matrix, dtype=float)
        n_a = self.n_actuators
        if p.ndim != 2 or p.shape[1] != n_a or not 1 <= p.shape[0] <= n_a:
            raise ValueError(f"hand {self.name!r}: synergy_matrix must be (n_s, {n_a}) with 1 <= n_s <= {n_a}")
        for key, n in (("synergy_mean", n_a), ("synergy_low", p.shape[0]), ("synergy_high", p.shape[0])):
            if np.asarray(getattr(self, key)).shape != (n,):
                raise ValueError(f"hand {self.name!r}: {key} must have {n} entries")
        if np.any(np.asarray(self.synergy_low) >= np.asarray(self.synergy_high)):
            raise ValueError(f"hand {self.name!r}: synergy_low must be below synergy_high")

    @property
    def n_synergies(self) -> int:
        return len(self.synergy_matrix)

    @property
    def P(self) -> np.ndarray:  # noqa: N802 - the thesis's symbol
        return np.asarray(self.synergy_matrix, dtype=float)

    def synergy_actuation(self):
        """The synergy subspace for the planner (:class:`SynergyActuation`)."""
        return SynergyActuation(
            mean=np.asarray(self.synergy_mean, dtype=float),
            matrix=self.P,
            sigma_low=np.asarray(self.synergy_low, dtype=float),
            sigma_high=np.asarray(self.synergy_high, dtype=float),
        )

    def sigma_to_references(self, sigma: np.ndarray) -> np.ndarray:
        """Servo references ``qbar + P^T sigma`` (actuated coordinates, rad), seed 002 eq. 3.1."""
        return np.asarray(self.synergy_mean) + self.P.T @ np.asarray(sigma, dtype=float)

    def action_transform(
        self, control: str, ctrl_low: np.ndarray, ctrl_high: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(offset, matrix)`` with controls ``offset + matrix @ a`` (see the module docstring)."""
        p = self.P
        if control == "position":
            lo, hi = np.asarray(self.synergy_low), np.asarray(self.synergy_high)
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            return np.asarray(self.synergy_mean) + p.T @ mid, p.T * half[None, :]
        if control == "torque":
            tau_max = self.torque_limits
            scale = np.array([min(tau_max[np.abs(row) > 0.05] / np.abs(row[np.abs(row) > 0.05])) for row in p])
            return np.zeros(self.n_actuators), p.T * scale[None, :]
        raise ValueError(f"control={control!r} has no synergy action transform; expected 'position' or 'torque'")


def synergy_hand(
    base: HandModel, n_synergies: int = DEFAULT_N_SYNERGIES, fit: SynergyFit | None = None
) -> SynergyHandModel:
    """``base`` driven by its first ``n_synergies`` principal components (default: the shipped DLR/HIT II fit)."""
    fit = fit or SynergyFit.load()
    n_a = base.n_actuators
    if fit.mean.shape != (n_a,):
        raise ValueError(f"the synergy fit has {fit.mean.shape[0]} coordinates; hand {base.name!r} has {n_a} actuators")
    if not (isinstance(n_synergies, int | np.integer) and 1 <= n_synergies <= n_a):
        raise ValueError(f"n_synergies={n_synergies!r} must be an integer in [1, {n_a}]")
    k = int(n_synergies)
    lo, hi = fit.score_low[:k], fit.score_high[:k]
    widen = 0.25 * (hi - lo)
    values: dict[str, Any] = {f.name: getattr(base, f.name) for f in fields(base)}
    values.update(
        name=f"{base.name}_synergy",
        description=f"{base.description} -- actuated by {k} synergies (seed 002, eq. 3.1)",
        synergy_mean=tuple(float(v) for v in fit.mean),
        synergy_matrix=tuple(tuple(float(v) for v in row) for row in fit.components[:k]),
        synergy_low=tuple(float(v) for v in lo - widen),
        synergy_high=tuple(float(v) for v in hi + widen),
    )
    return SynergyHandModel(**values)


def synergy_actuation(hand: HandModel):
    """The hand's synergy subspace for the planner, or None for a fully actuated hand."""
    fn = getattr(hand, "synergy_actuation", None)
    return fn() if fn is not None else None
