"""Parametric sensitivity of the grasp NLP and the predictor-corrector step (seed 002, eqs. 4.15-4.24).

With the problem in the form of eqs. 4.15-4.17 (``min f(x, a)`` s.t. ``h(x, a) = 0``, ``g(x, a) <= 0``)
and a KKT point ``(x*, lambda*, mu*)``, differentiating the KKT conditions of the *active* constraints
with respect to the parameters ``a`` gives the linear system of eq. 4.18 / 4.22-4.24::

    [ H     A^T ] [ dx/da      ]     [ d(grad_x L)/da ]
    [ A     0   ] [ dlambda/da ] = - [ dc_A/da        ]

with ``L = f + lambda^T c`` (CasADi's sign convention), ``H`` its Hessian in ``x``, ``A`` the Jacobian of
the active constraints ``c_A`` (the equalities, the inequalities at a bound with a non-zero multiplier
and the active variable bounds). Inactive inequalities get zero multipliers (ipopt's interior-point
multipliers of inactive constraints are small but not zero and spoil the system) and the equality
multipliers are kept (design/MEASURED.md).

The inequalities of eq. 4.19-4.22 (``V [dx ...] <= T da``) are honoured by a parametric active-set
continuation: the step ``da`` is followed until the first *event* -- an inactive constraint reaching
its bound along the linear prediction, or an active multiplier reaching zero -- the active set is
updated there, and the rest of the step is predicted from the new set (at most ``max_events`` times).

The optional *corrector* is a Newton step on the KKT conditions of the active set at the new
parameters (the predicted point, the new ``a``): it removes the linearisation error that makes the
pure predictor drift from the optimum (the thesis's ~3x objective ratio).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dexgym.planner._buffered import BufferedFunction
from dexgym.planner.nlp import GraspNLP, GraspSolution

#: a constraint counts as at its bound within this (constraint units)
ACTIVE_TOL = 1e-6
#: ... and as active when its multiplier exceeds this in magnitude
MULTIPLIER_TOL = 1e-7


@dataclass
class ActiveSet:
    """Active constraints of a KKT point.

    Attributes:
        rows: indices of active rows of ``g``; side: +1 at the upper bound, -1 at the lower, 0 an equality.
        bounds: indices of variables at an active bound; bound_side: +1 upper, -1 lower.
    """

    rows: np.ndarray
    side: np.ndarray
    bounds: np.ndarray
    bound_side: np.ndarray

    @property
    def size(self) -> int:
        return len(self.rows) + len(self.bounds)


@dataclass
class StepReport:
    """What one sensitivity step did."""

    events: int
    corrector_iterations: int
    predictor_time_s: float
    corrector_time_s: float

    @property
    def time_s(self) -> float:
        return self.predictor_time_s + self.corrector_time_s


class KKTSensitivity:
    """Sensitivities ``dx*/da`` of a :class:`GraspNLP` and predictor-corrector steps along ``a``.

    Args:
        nlp: the grasp NLP.
        corrector_iterations: Newton iterations of the corrector after each prediction (0 = predictor only).
        max_events: active-set changes followed within one step.
        hessian_refresh: the KKT matrix and the parameter derivatives (the expensive second-order part) are
            re-evaluated every this many steps, or sooner when the active set changes; in between the last
            ones are reused (a simplified-Newton predictor; the corrector always uses first-order data at the
            new point). 1 (default) re-evaluates every step: the exact sensitivity.
    """

    def __init__(
        self, nlp: GraspNLP, corrector_iterations: int = 1, max_events: int = 8, hessian_refresh: int = 1
    ) -> None:
        if corrector_iterations < 0:
            raise ValueError(f"corrector_iterations={corrector_iterations!r} must be >= 0")
        if not (isinstance(hessian_refresh, int | np.integer) and hessian_refresh >= 1):
            raise ValueError(f"hessian_refresh={hessian_refresh!r} must be a positive integer")
        self.hessian_refresh = int(hessian_refresh)
        self._cache: tuple | None = None
        self._cached_sensitivity: tuple[np.ndarray, np.ndarray] | None = None  # of the cached evaluation
        self._last_x: np.ndarray | None = None
        self.nlp = nlp
        self.corrector_iterations = int(corrector_iterations)
        self.max_events = int(max_events)
        x, p, z, g = nlp._x, nlp._p, nlp._z, nlp._g
        lam = ca.SX.sym("lam", g.shape[0])
        lag = z + ca.dot(lam, g)
        a_idx = nlp.layout.p["a"]
        grad_l = ca.gradient(lag, x)
        hess = ca.jacobian(grad_l, x)
        jg = ca.jacobian(g, x)
        jg_a = ca.jacobian(g, p[a_idx])  # w.r.t. the pose only (SX: its entries are symbols)
        hxa = ca.jacobian(grad_l, p[a_idx])
        grad_f = ca.gradient(z, x)
        # dense outputs evaluated on numpy buffers (an ordinary CasADi call costs more than the arithmetic)
        self._kkt = BufferedFunction(
            "kkt", [x, p, lam], [hess, jg, jg_a, hxa, grad_f, g], ("H", "Jg", "Jga", "Hxa", "grad_f", "g")
        )
        self._first_order = BufferedFunction("first_order", [x, p], [grad_f, g, jg], ("grad_f", "g", "Jg"))
        self._g = BufferedFunction("g", [x, p], [g], ("g",))
        self.is_eq = nlp.lbg == nlp.ubg
        self.last_report: StepReport | None = None

    # ------------------------------------------------------------------ active set
    def active_set(self, sol: GraspSolution, g: np.ndarray | None = None) -> ActiveSet:
        """Active constraints of a KKT point (see the module docstring)."""
        nlp = self.nlp
        if sol.active is not None:  # carried along by the steps: never re-guessed from tolerances
            return sol.active
        if g is None:
            g = sol.g if sol.g is not None else nlp.constraints(sol.x, sol.p)
        lam = sol.lam_g
        upper = ~self.is_eq & (g >= nlp.ubg - ACTIVE_TOL) & (lam > MULTIPLIER_TOL)
        lower = ~self.is_eq & (g <= nlp.lbg + ACTIVE_TOL) & (lam < -MULTIPLIER_TOL)
        rows = np.nonzero(self.is_eq | upper | lower)[0]
        side = np.where(upper[rows], 1, np.where(lower[rows], -1, 0))
        x, lx = sol.x, sol.lam_x
        bu = (x >= nlp.ubx - ACTIVE_TOL) & (lx > MULTIPLIER_TOL)
        bl = (x <= nlp.lbx + ACTIVE_TOL) & (lx < -MULTIPLIER_TOL)
        bounds = np.nonzero(bu | bl)[0]
        return ActiveSet(rows, side, bounds, np.where(bu[bounds], 1, -1))

    def clean_multipliers(self, sol: GraspSolution, active: ActiveSet) -> tuple[np.ndarray, np.ndarray]:
        """Multipliers with those of inactive inequalities and bounds set to zero."""
        lam_g = np.zeros_like(sol.lam_g)
        lam_g[active.rows] = sol.lam_g[active.rows]
        lam_x = np.zeros_like(sol.lam_x)
        lam_x[active.bounds] = sol.lam_x[active.bounds]
        return lam_g, lam_x

    # ------------------------------------------------------------------ linear algebra
    @staticmethod
    def _kkt_matrix(h: np.ndarray, jg: np.ndarray, active: ActiveSet) -> np.ndarray:
        nx = h.shape[0]
        a = np.vstack([jg[active.rows], np.eye(nx)[active.bounds]])
        n_c = a.shape[0]
        k = np.zeros((nx + n_c, nx + n_c))
        k[:nx, :nx] = h
        k[:nx, nx:] = a.T
        k[nx:, :nx] = a
        return k

    @staticmethod
    def _solve(k: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        try:
            return np.linalg.solve(k, rhs)
        except np.linalg.LinAlgError:  # dependent active constraints (LICQ fails): least squares
            return np.linalg.lstsq(k, rhs, rcond=None)[0]

    def _reuse(self, sol: GraspSolution, active: ActiveSet, g: np.ndarray) -> dict[str, np.ndarray] | None:
        """Second-order data of a recent step on the same path (``sol`` is the last step's output), when
        ``hessian_refresh`` allows it and the active set is unchanged."""
        if self._cache is None or self.hessian_refresh == 1 or not np.array_equal(sol.x, self._last_x):
            return None
        ev, cached_active, age = self._cache
        same = (
            np.array_equal(cached_active.rows, active.rows)
            and np.array_equal(cached_active.side, active.side)
            and np.array_equal(cached_active.bounds, active.bounds)
        )
        if not same or age + 1 >= self.hessian_refresh:
            return None
        self._cache = (ev, cached_active, age + 1)
        return dict(ev, g=g)

    def _evaluate(self, x: np.ndarray, p: np.ndarray, lam_g: np.ndarray) -> dict[str, np.ndarray]:
        """H, Jg, Jga, Hxa, grad_f, g at a point (copies)."""
        return self._kkt(x, p, lam_g)

    # ------------------------------------------------------------------ sensitivities
    def sensitivity(self, sol: GraspSolution) -> tuple[np.ndarray, np.ndarray, ActiveSet]:
        """``(dx/da, dlambda_A/da, active set)`` at a KKT point (eqs. 4.18, 4.22-4.24)."""
        active = self.active_set(sol)
        lam_g, _ = self.clean_multipliers(sol, active)
        ev = self._evaluate(sol.x, sol.p, lam_g)
        return (*self._sensitivity(ev, active), active)

    def _sensitivity(self, ev: dict[str, np.ndarray], active: ActiveSet) -> tuple[np.ndarray, np.ndarray]:
        nx = ev["H"].shape[0]
        k = self._kkt_matrix(ev["H"], ev["Jg"], active)
        rhs = np.vstack([ev["Hxa"], ev["Jga"][active.rows], np.zeros((len(active.bounds), ev["Hxa"].shape[1]))])
        sol = self._solve(k, -rhs)
        return sol[:nx], sol[nx:]

    # ------------------------------------------------------------------ stepping
    def step(self, sol: GraspSolution, a_new: np.ndarray) -> GraspSolution:
        """The grasp at pose ``a_new`` predicted from the KKT point ``sol`` (plus the corrector).

        The returned point carries its multipliers (those of inactive constraints zero) and ``g``,
        so that it can be stepped from again; its ``solve_time_s`` is the whole step's wall time.
        """
        nlp = self.nlp
        t0 = time.perf_counter()
        g0 = sol.g if sol.g is not None else nlp.constraints(sol.x, sol.p)
        active = self.active_set(sol, g0)
        lam_g, lam_x = self.clean_multipliers(sol, active)
        x, p = sol.x.copy(), sol.p.copy()
        a = nlp.pose_of(p)
        remaining = np.asarray(a_new, dtype=float) - a
        ev = self._reuse(sol, active, g0)
        if ev is None:
            ev = self._evaluate(x, p, lam_g)
            self._cache = (ev, active, 0)
            self._cached_sensitivity = None
        g = ev["g"]
        events = 0
        while True:
            if events == 0 and self._cached_sensitivity is not None:
                # a reused evaluation on the same active set: the same KKT system, so the same dx/da, dlambda/da
                dxda, dlda = self._cached_sensitivity
            else:
                dxda, dlda = self._sensitivity(ev, active)
                if events == 0 and self.hessian_refresh > 1:
                    self._cached_sensitivity = (dxda, dlda)
            dx, dl = dxda @ remaining, dlda @ remaining
            dg = ev["Jg"] @ dx + ev["Jga"] @ remaining
            frac, event = self._first_event(x, g, dx, dg, dl, lam_g, lam_x, active)
            n_rows = len(active.rows)
            x = x + frac * dx
            g = g + frac * dg
            lam_g[active.rows] += frac * dl[:n_rows]
            lam_x[active.bounds] += frac * dl[n_rows:]
            a = a + frac * remaining
            remaining = (1.0 - frac) * remaining
            if event is None or events >= self.max_events:
                break
            events += 1
            active = self._update(active, event, lam_g, lam_x)
            ev["g"] = g
        a = a + remaining  # past max_events: the rest of the step is taken with the last prediction
        p = nlp.with_pose(p, a)
        t1 = time.perf_counter()
        status, iters, g_new = "predicted", 0, None
        for _ in range(self.corrector_iterations):
            out = self._correct(x, p, lam_g, lam_x, active, ev["H"])
            if out is None:
                break
            x, lam_g, lam_x, active, g_new = out
            iters += 1
            status = "corrected"
        t2 = time.perf_counter()
        self.last_report = StepReport(events, iters, t1 - t0, t2 - t1)
        out_sol = nlp.point(x, p, lam_g, lam_x, status, g=g_new)
        out_sol.active = active
        out_sol.solve_time_s = t2 - t0
        self._last_x = out_sol.x
        return out_sol

    def _first_event(
        self,
        x: np.ndarray,
        g: np.ndarray,
        dx: np.ndarray,
        dg: np.ndarray,
        dl: np.ndarray,
        lam_g: np.ndarray,
        lam_x: np.ndarray,
        active: ActiveSet,
    ) -> tuple[float, tuple | None]:
        """The fraction of the step to the first active-set event along the linear prediction."""
        nlp = self.nlp
        frac, event = 1.0, None
        inactive = ~self.is_eq
        inactive[active.rows] = False
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for bound, sign in ((nlp.ubg, 1), (nlp.lbg, -1)):
                rate = sign * dg
                t = np.where(inactive & (rate > 1e-12) & np.isfinite(bound), sign * (bound - g) / rate, np.inf)
                k = int(np.argmin(t))
                if t[k] < frac:
                    frac, event = max(float(t[k]), 0.0), ("row", k, sign)
            free = np.ones(len(x), dtype=bool)
            free[active.bounds] = False
            for bound, sign in ((nlp.ubx, 1), (nlp.lbx, -1)):
                rate = sign * dx
                t = np.where(free & (rate > 1e-12) & np.isfinite(bound), sign * (bound - x) / rate, np.inf)
                k = int(np.argmin(t))
                if t[k] < frac:
                    frac, event = max(float(t[k]), 0.0), ("bound", k, sign)
            # active inequality multipliers shrinking to zero (the constraint leaves the active set)
            sides = np.concatenate([active.side, active.bound_side])
            lams = np.concatenate([lam_g[active.rows], lam_x[active.bounds]])
            shrink = (sides != 0) & (sides * dl < -1e-12)
            t = np.where(shrink, -lams / dl, np.inf)
            t = np.where(t >= 0, t, np.inf)
            if t.size:
                k = int(np.argmin(t))
                if t[k] < frac:
                    n_rows = len(active.rows)
                    frac, event = float(t[k]), ("drop_row", k, 0) if k < n_rows else ("drop_bound", k - n_rows, 0)
        return frac, event

    def _update(self, active: ActiveSet, event: tuple, lam_g: np.ndarray, lam_x: np.ndarray) -> ActiveSet:
        kind, k, sign = event
        rows, side, bounds, bside = active.rows, active.side, active.bounds, active.bound_side
        if kind == "row":
            rows, side = np.append(rows, k), np.append(side, sign)
            lam_g[k] = 0.0
        elif kind == "drop_row":
            lam_g[rows[k]] = 0.0
            rows, side = np.delete(rows, k), np.delete(side, k)
        elif kind == "bound":
            bounds, bside = np.append(bounds, k), np.append(bside, sign)
            lam_x[k] = 0.0
        else:
            lam_x[bounds[k]] = 0.0
            bounds, bside = np.delete(bounds, k), np.delete(bside, k)
        return ActiveSet(rows, side, bounds, bside)

    def _violation(self, x: np.ndarray, g: np.ndarray) -> float:
        nlp = self.nlp
        v = max(np.max(nlp.lbg - g, initial=0.0), np.max(g - nlp.ubg, initial=0.0))
        return float(max(v, np.max(nlp.lbx - x, initial=0.0), np.max(x - nlp.ubx, initial=0.0)))

    def _correct(
        self,
        x: np.ndarray,
        p: np.ndarray,
        lam_g: np.ndarray,
        lam_x: np.ndarray,
        active: ActiveSet,
        hess: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, ActiveSet, np.ndarray] | None:
        """A (simplified) Newton step on the KKT conditions of the active set at the new parameters.

        The Hessian of the predictor is reused; the gradient, constraints and their Jacobian are
        evaluated at the predicted point. Inactive constraints the step pushes past their bounds join
        the active set and the step is redone; active inequalities whose new multiplier has the wrong
        sign leave it. Returns None (keep the prediction) if the step does not reduce the violation.
        """
        nlp = self.nlp
        ev = self._first_order(x, p)
        viol0 = self._violation(x, ev["g"])
        nx = len(x)
        for _ in range(4):
            k = self._kkt_matrix(hess, ev["Jg"], active)
            bound_g = np.where(active.side > 0, nlp.ubg[active.rows], nlp.lbg[active.rows])
            bound_x = np.where(active.bound_side > 0, nlp.ubx[active.bounds], nlp.lbx[active.bounds])
            rhs = np.concatenate([-ev["grad_f"], -(ev["g"][active.rows] - bound_g), -(x[active.bounds] - bound_x)])
            sol = self._solve(k, rhs)
            if not np.all(np.isfinite(sol)):
                return None
            x_new = x + sol[:nx]
            n_rows = len(active.rows)
            lam_rows, lam_b = sol[nx : nx + n_rows], sol[nx + n_rows :]
            g_new = self._g(x_new, p)["g"]
            inactive = ~self.is_eq
            inactive[active.rows] = False
            over, under = inactive & (g_new > nlp.ubg + ACTIVE_TOL), inactive & (g_new < nlp.lbg - ACTIVE_TOL)
            free = np.ones(nx, dtype=bool)
            free[active.bounds] = False
            bover, bunder = free & (x_new > nlp.ubx + ACTIVE_TOL), free & (x_new < nlp.lbx - ACTIVE_TOL)
            wrong = (active.side != 0) & (active.side * lam_rows < 0)
            wrong_b = active.bound_side * lam_b < 0
            if not (over.any() or under.any() or bover.any() or bunder.any() or wrong.any() or wrong_b.any()):
                if self._violation(x_new, g_new) > max(viol0, 10 * ACTIVE_TOL):
                    return None
                lam_g_new = np.zeros_like(lam_g)
                lam_g_new[active.rows] = lam_rows
                lam_x_new = np.zeros_like(lam_x)
                lam_x_new[active.bounds] = lam_b
                return x_new, lam_g_new, lam_x_new, active, g_new
            keep, keep_b = ~wrong, ~wrong_b
            new_rows = np.nonzero(over | under)[0]
            new_b = np.nonzero(bover | bunder)[0]
            active = ActiveSet(
                np.concatenate([active.rows[keep], new_rows]),
                np.concatenate([active.side[keep], np.where(over[new_rows], 1, -1)]),
                np.concatenate([active.bounds[keep_b], new_b]),
                np.concatenate([active.bound_side[keep_b], np.where(bover[new_b], 1, -1)]),
            )
        return None
