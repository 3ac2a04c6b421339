"""Per-step grasp quality: force closure, Ferrari-Canny epsilon (cached, with a stated error bound), friction margin.

**Cost (measured on this 2-core machine, ``HoldForce-v0`` with its default disturbances, dlr_hit2,
5 fingertip contacts, 8-edge pyramids, 4 episodes of 125 steps; ``env.step`` itself: median 640 us).**
The exact epsilon needs a 6-D convex hull of 40 primitive wrenches (~1700 facets): ~3 ms with qhull
(option ``QJ``; 6 ms with its default exact merging) -- several environment steps. With
:class:`GraspQualityMonitor` defaults (cached epsilon, ``abs_tol=0.01``, ``rel_tol=0.1``) a call costs
median 215 us, mean 600 us, p95 3.2 ms: force closure ~60 us (SVD + DAQP QP), epsilon from the cache
~25 us, exact recomputation on 12 % of the steps; the stated error bound had median 0.014 and max
0.033 (<= 10 % of epsilon ~0.25-0.30). Building the :class:`~dexgym.grasp.state.GraspState` from
``env.unwrapped.contacts`` adds ~100 us. ``epsilon="exact"`` costs ~3.3 ms per call, ``"off"`` (force
closure and friction margin only) ~140 us.

:class:`EpsilonTracker` re-uses the hull of an earlier step and returns an estimate with a
rigorous error bound, recomputing the hull only when that bound exceeds a tolerance.

**The bound.** ``eps(W) = max(0, min_{|u|=1} h_W(u))`` with ``h_W(u) = max_j u . w_j`` the support
function. Upper bound: for any set ``U`` of unit directions, ``eps(W') <= max(0, min_{u in U} h_W'(u))``;
the tracker keeps the facet normals ``U`` of the last exact hull nearest the origin. Lower bound:
let wrench ``w_j`` move by ``Delta_j`` (same contact and edge order) and let ``beta_j`` be the smallest
offset (distance from the origin) of the old facets through vertex ``j``. Every unit ``u`` lies in
the normal cone of some old vertex ``j`` (the cone spanned by the normals of its facets), where
``u . w_j >= beta_j`` (a normalised positive combination of facet normals ``u_k`` has
``u . w_j >= min_k u_k . w_j``), so ``h_W'(u) >= u . w'_j >= beta_j - |Delta_j|`` and
``eps(W') >= max(0, min_j (beta_j - |Delta_j|))`` (>= ``eps(W) - max_j |Delta_j|``). The tracker returns
``estimate`` (the upper bound) and ``error_bound = estimate - lower bound``: the exact value lies in
``[estimate - error_bound, estimate]``.
"""

from __future__ import annotations

import numpy as np

from dexgym.grasp._checks import positive_float, positive_int
from dexgym.grasp.closure import MARGIN_TOL, _force_closure
from dexgym.grasp.quality import _hull, _primitive_wrenches
from dexgym.grasp.state import GraspState


class EpsilonTracker:
    """Ferrari-Canny epsilon along a trajectory, from a cached hull (see the module docstring).

    Args:
        abs_tol: recompute when the error bound exceeds this (wrench units, N).
        rel_tol: ... or exceeds ``rel_tol`` times the last exact epsilon.
        n_directions: facet normals kept from an exact hull (those nearest the origin).
    """

    def __init__(self, abs_tol: float = 1e-2, rel_tol: float = 0.1, n_directions: int = 64) -> None:
        self.abs_tol = positive_float("abs_tol", abs_tol, allow_zero=True)
        self.rel_tol = positive_float("rel_tol", rel_tol, allow_zero=True)
        self.n_directions = positive_int("n_directions", n_directions)
        self._key: object = None
        self._w0: np.ndarray | None = None
        self._eps0 = 0.0
        self._dirs: np.ndarray | None = None
        self._beta: np.ndarray | None = None
        self.n_exact = 0
        self.n_cached = 0

    def reset(self) -> None:
        """Forget the cached hull."""
        self._key, self._w0, self._dirs = None, None, None

    def exact(self, wrenches: np.ndarray, key: object = None) -> float:
        """Exact epsilon (qhull), refreshing the cache."""
        hull = _hull(wrenches)
        self.n_exact += 1
        self._key, self._w0 = key, np.array(wrenches, dtype=float)
        if hull is None:
            self._eps0, self._dirs = 0.0, None
            return 0.0
        offsets = -hull.equations[:, -1]
        order = np.argsort(offsets)[: self.n_directions]
        self._dirs = hull.equations[order, :-1].copy()
        self._eps0 = max(0.0, float(offsets.min()))
        # beta_j: smallest offset of the facets through vertex j (inf for points that are no vertex)
        beta = np.full(len(self._w0), np.inf)
        np.minimum.at(beta, hull.simplices.ravel(), np.repeat(offsets, hull.simplices.shape[1]))
        self._beta = beta
        return self._eps0

    def __call__(self, wrenches: np.ndarray, key: object = None) -> tuple[float, float]:
        """``(epsilon estimate, error bound)`` for primitive wrenches (k, 6) in a fixed contact/edge order.

        ``key`` identifies the contact set (e.g. the tuple of fingers in contact); the hull is
        recomputed whenever it or the number of wrenches changes. The bound is 0 after a recomputation.
        """
        w = np.asarray(wrenches, dtype=float)
        if self._w0 is None or key != self._key or w.shape != self._w0.shape or self._dirs is None:
            return self.exact(w, key), 0.0
        moved = np.sqrt(((w - self._w0) ** 2).sum(axis=1))
        lower = max(0.0, float((self._beta - moved).min()))
        estimate = max(0.0, float((self._dirs @ w.T).max(axis=1).min()))
        bound = estimate - lower
        if bound > max(self.abs_tol, self.rel_tol * self._eps0):
            return self.exact(w, key), 0.0
        self.n_cached += 1
        return estimate, max(bound, 0.0)


class GraspQualityMonitor:
    """The per-step quality dict ``{force_closure, epsilon, epsilon_error_bound, friction_margin}``.

    Args:
        n_edges: pyramid edges for force closure and epsilon.
        torque_scale_m: the characteristic length ``L`` of the wrench space (m), e.g. the object's radius.
        epsilon: ``cached`` (:class:`EpsilonTracker`), ``exact`` (qhull every call) or ``off``.
        tracker: options of the :class:`EpsilonTracker`.
    """

    def __init__(
        self,
        n_edges: int = 8,
        torque_scale_m: float = 0.03,
        epsilon: str = "cached",
        tracker: EpsilonTracker | None = None,
    ) -> None:
        if epsilon not in ("cached", "exact", "off"):
            raise ValueError(f"epsilon={epsilon!r} is not an epsilon mode; expected 'cached', 'exact' or 'off'")
        self.n_edges = positive_int("n_edges", n_edges, minimum=3)
        self.torque_scale_m = positive_float("torque_scale_m", torque_scale_m)
        self.mode = epsilon
        self.tracker = tracker or EpsilonTracker()

    def __call__(self, state: GraspState) -> dict[str, float | bool]:
        """Quality of one instant (see the class docstring); ``friction_margin`` in N (from the solver forces)."""
        f = state.forces  # a GraspState is validated when built: the checks are skipped here
        if state.n_contacts == 0:
            return {"friction_margin": np.inf, "force_closure": False, "epsilon": 0.0, "epsilon_error_bound": 0.0}
        out: dict[str, float | bool] = {
            "friction_margin": float((state.mu * f[:, 0] - np.hypot(f[:, 1], f[:, 2])).min())
        }
        out["force_closure"] = _force_closure(
            state.G, state.mu, self.n_edges, None, "pyramid", MARGIN_TOL
        ).force_closure
        if self.mode == "off":
            out["epsilon"], out["epsilon_error_bound"] = float("nan"), float("nan")
            return out
        w = _primitive_wrenches(state.G, state.mu, self.n_edges, self.torque_scale_m)
        key = (tuple(state.fingers.tolist()), tuple(state.is_tip.tolist()))
        if self.mode == "exact":
            out["epsilon"], out["epsilon_error_bound"] = self.tracker.exact(w, key), 0.0
        else:
            out["epsilon"], out["epsilon_error_bound"] = self.tracker(w, key)
        return out
