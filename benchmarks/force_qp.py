"""How fast and how exact are dexgym's grasp-force optimisers (seed 000's QP, seed 003's LP, exact-cone SOCPs)?

Instances: random grasps of 4-5 contacts by the DLR/HIT II hand's kinematics (``dlr_hit2``): a random
subset of 4-5 fingers at random joint angles within their limits; each contact is on its fingertip
sphere, facing the centroid of the fingertips (the "object"); the normal (into the object) is the
direction to the centroid tilted by up to 20 deg; the object's centre of mass is the centroid plus up
to 5 mm; the load is the weight of 0.1-1 kg plus a random force (<= 3 N per axis) and moment
(<= 0.05 N m); mu in [0.3, 0.8]; torque limits the hand's own (0.6 / 1.2 / 0.8 N m) scaled by a random
factor in [0.15, 1] per instance (weaker motors, so that the limits bind in a share of the instances);
J the contact-frame
Jacobian in the 15 actuated coordinates (J C). Only instances whose pyramid LP is feasible (by the
reference solver) are kept, until ``--n`` of them.

For each method (``qp``, ``lp``, ``socp``, ``socp_qp``; 8-edge pyramids) and instance we time

* ``solver`` -- the solver call alone (``ForceSolution.solve_time_s``: the buffered CasADi/DAQP
  evaluation, or Clarabel's setup + solve);
* ``solve()`` -- the whole ``ForceOptimizer.solve`` call a user pays for (argument checks, assembly,
  the certificate check, the result object),

the time to report an infeasible instance (the same ``solve()`` call, side by side with the feasible
ones: ``relax=False`` reports DAQP's infeasibility exit at once, the default adds the least-infeasible
forces), and the objective's relative gap to a reference: cvxpy (Clarabel backend at 1e-10 tolerances) when
cvxpy is installed, else the same problems built independently here and solved by Clarabel at 1e-10.
cvxpy is not a dexgym dependency (``pip install cvxpy`` to run the comparison).

Usage::

    python benchmarks/force_qp.py            # 1000 instances, ~1-2 minutes on 2 cores
    python benchmarks/force_qp.py --n 200
"""

from __future__ import annotations

import argparse
import time
import warnings

import clarabel
import numpy as np
import scipy.sparse as sp

from dexgym.grasp import (
    METHODS,
    ForceOptimizer,
    contact_frames,
    contact_hand_jacobian,
    grasp_matrix,
    kinematic_point_jacobians,
    pyramid_halfspaces,
)
from dexgym.hands import make_hand
from dexgym.kinematics import HandKinematics

try:
    from benchmarks._common import format_table, write_json
except ImportError:  # run as a script from benchmarks/
    from _common import format_table, write_json

N_EDGES = 8
TIGHT = 1e-10


def _tilt(v: np.ndarray, max_rad: float, rng: np.random.Generator) -> np.ndarray:
    """``v`` (unit) turned by a random angle <= max_rad about a random perpendicular axis."""
    axis = np.cross(v, rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    ang = rng.uniform(0.0, max_rad)
    return np.cos(ang) * v + np.sin(ang) * np.cross(axis, v)


def make_instances(n: int, seed: int, feasible) -> tuple[list[dict], list[dict], int]:
    """``(n feasible instances, the infeasible ones drawn on the way, number drawn)`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    hand = make_hand("dlr_hit2")
    kin = HandKinematics(hand)
    c = hand.coupling_matrix()
    ranges = hand.actuated_ranges
    lim = hand.torque_limits
    out, rejected, tried = [], [], 0
    while len(out) < n:
        tried += 1
        theta = rng.uniform(ranges[:, 0], ranges[:, 1])
        q = c @ theta
        n_c = int(rng.integers(4, 6))
        fingers = np.sort(rng.choice(len(hand.fingers), n_c, replace=False))
        tips = kin.fingertip_positions(q)[fingers]
        centre = tips.mean(axis=0)
        to_centre = centre - tips
        to_centre /= np.linalg.norm(to_centre, axis=1, keepdims=True)
        radii = np.array([hand.fingers[f].tip_radius_m for f in fingers])
        points = tips + radii[:, None] * to_centre
        normals = np.array([_tilt(v, np.deg2rad(20.0), rng) for v in to_centre])
        frames = contact_frames(normals)
        com = centre + rng.uniform(-0.005, 0.005, 3)
        g = grasp_matrix(points, frames, com)
        jacp, _ = kinematic_point_jacobians(kin, q, points, fingers)
        j = contact_hand_jacobian(jacp, frames, coupling=c)
        mass = rng.uniform(0.1, 1.0)
        w = np.r_[0.0, 0.0, -9.81 * mass, np.zeros(3)] + np.r_[rng.uniform(-3, 3, 3), rng.uniform(-0.05, 0.05, 3)]
        tau_max = lim * rng.uniform(0.15, 1.0)  # weaker motors too, so that torque limits bind
        inst = {"G": g, "J": j, "w": w, "mu": float(rng.uniform(0.3, 0.8)), "tau_max": tau_max, "n": n_c}
        if feasible(inst):
            out.append(inst)
        else:
            rejected.append(inst)
    return out, rejected, tried


# ---------------------------------------------------------------------------- references
def _clarabel_reference(inst: dict, objective: str, cone: str) -> tuple[str, float]:
    """The problem built here from scratch and solved by Clarabel at tight tolerances."""
    g, j, w, mu, lim = inst["G"], inst["J"], inst["w"], inst["mu"], inst["tau_max"]
    n = g.shape[1] // 3
    nf, nj = 3 * n, j.shape[1]
    rows = [g, j.T, -j.T]
    b = [-w, lim, lim]
    fn = np.zeros((n, nf))
    fn[np.arange(n), np.arange(0, nf, 3)] = -1.0
    rows.append(fn)
    b.append(np.zeros(n))
    n_nonneg = 2 * nj + n
    cones = [clarabel.ZeroConeT(6)]
    if cone == "pyramid":
        rows.append(np.kron(np.eye(n), pyramid_halfspaces(mu, N_EDGES)))
        b.append(np.zeros(n * N_EDGES))
        cones.append(clarabel.NonnegativeConeT(n_nonneg + n * N_EDGES))
    else:
        cones.append(clarabel.NonnegativeConeT(n_nonneg))
        rows.append(-np.kron(np.eye(n), np.diag([mu, 1.0, 1.0])))
        b.append(np.zeros(nf))
        cones += [clarabel.SecondOrderConeT(3) for _ in range(n)]
    if objective == "torque":
        p, q = sp.csc_matrix(np.triu(j @ j.T)), np.zeros(nf)
    else:
        p, q = sp.csc_matrix((nf, nf)), np.tile([1.0, 0.0, 0.0], n)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = TIGHT
    res = clarabel.DefaultSolver(p, q, sp.csc_matrix(np.vstack(rows)), np.concatenate(b), cones, settings).solve()
    return str(res.status), float(res.obj_val)


def _cvxpy_reference(inst: dict, objective: str, cone: str) -> tuple[str, float, float]:
    import cvxpy as cp

    g, j, w, mu, lim = inst["G"], inst["J"], inst["w"], inst["mu"], inst["tau_max"]
    n = g.shape[1] // 3
    f = cp.Variable(3 * n)
    cons = [g @ f == -w, j.T @ f <= lim, j.T @ f >= -lim, f[0::3] >= 0]
    if cone == "pyramid":
        cons.append(np.kron(np.eye(n), pyramid_halfspaces(mu, N_EDGES)) @ f <= 0)
    else:
        cons += [cp.norm(f[3 * i + 1 : 3 * i + 3]) <= mu * f[3 * i] for i in range(n)]
    obj = 0.5 * cp.sum_squares(j.T @ f) if objective == "torque" else cp.sum(f[0::3])
    prob = cp.Problem(cp.Minimize(obj), cons)
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # "may be inaccurate" at 1e-10: the status is reported instead
        warnings.simplefilter("ignore", UserWarning)
        prob.solve(solver="CLARABEL", tol_gap_abs=TIGHT, tol_gap_rel=TIGHT, tol_feas=TIGHT)
    return prob.status, float(prob.value) if prob.value is not None else np.nan, time.perf_counter() - t0


# ---------------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=1000, help="number of feasible instances")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--no-cvxpy", action="store_true", help="use the built-in Clarabel reference even if cvxpy exists"
    )
    args = parser.parse_args()
    try:
        if args.no_cvxpy:
            raise ImportError
        import cvxpy  # noqa: F401

        reference = "cvxpy (Clarabel, tol 1e-10)"
    except ImportError:
        reference = "Clarabel, tol 1e-10, built independently here"

    def feasible(inst: dict) -> bool:
        return _clarabel_reference(inst, "normal_force", "pyramid")[0] == "Solved"

    t0 = time.perf_counter()
    instances, rejected, tried = make_instances(args.n, args.seed, feasible)
    print(f"{len(instances)} feasible instances of {tried} drawn ({time.perf_counter() - t0:.1f} s)")

    optimisers = {(m, n_c): ForceOptimizer(n_c, 15, N_EDGES, m) for m in METHODS for n_c in (4, 5)}
    # Timing: each method over every instance in a tight loop (after a short warm-up), as a
    # controller would call it; the references are computed afterwards, so they do not disturb it.
    solutions: dict[str, list] = {}
    timings: dict[str, tuple[list[float], list[float]]] = {}
    for method in METHODS:
        for inst in instances[:20]:
            optimisers[(method, inst["n"])].solve(inst["G"], inst["J"], inst["w"], inst["mu"], inst["tau_max"])
        sols, solver_t, call_t = [], [], []
        for inst in instances:
            opt = optimisers[(method, inst["n"])]
            t = time.perf_counter()
            sol = opt.solve(inst["G"], inst["J"], inst["w"], inst["mu"], inst["tau_max"])
            call_t.append(time.perf_counter() - t)
            solver_t.append(sol.solve_time_s)
            sols.append(sol)
        solutions[method], timings[method] = sols, (solver_t, call_t)
    rows, records = [], {}
    us = 1e6
    for method, (objective, cone) in METHODS.items():
        solver_t, call_t = timings[method]
        gaps, ref_t = [], []
        statuses: dict[str, int] = {}
        fallbacks, fallback_reasons = 0, []
        for inst, sol in zip(instances, solutions[method], strict=True):
            statuses[sol.status] = statuses.get(sol.status, 0) + 1
            if cone == "pyramid" and sol.solver != "daqp":
                fallbacks += 1
                fallback_reasons.append(sol.solver_status)
            if reference.startswith("cvxpy"):
                _, ref, tr = _cvxpy_reference(inst, objective, cone)
                ref_t.append(tr)
            else:
                _, ref = _clarabel_reference(inst, objective, cone)
            if sol.feasible and np.isfinite(ref):
                gaps.append(abs(sol.objective - ref) / max(abs(ref), 1e-12))
        row = {
            "method": method,
            "solver": "DAQP (casadi.conic, buffered)" if cone == "pyramid" else "Clarabel",
            "solver median us": float(np.median(solver_t) * us),
            "solver p95 us": float(np.percentile(solver_t, 95) * us),
            "solve() median us": float(np.median(call_t) * us),
            "solve() p95 us": float(np.percentile(call_t, 95) * us),
            "max rel gap": float(max(gaps)) if gaps else float("nan"),
            "median rel gap": float(np.median(gaps)) if gaps else float("nan"),
            "optimal": statuses.get("optimal", 0),
            "fallbacks": int(fallbacks),
        }
        if ref_t:
            row["cvxpy median us"] = float(np.median(ref_t) * us)
        rows.append(row)
        records[method] = {**row, "statuses": statuses, "n": len(instances), "fallback_reasons": fallback_reasons}
    # Infeasible instances met while drawing: every method must say so; how long does that take? Timed
    # as the feasible ones (the whole solve() call), in the same run: reported (relax=False: DAQP's own
    # infeasibility exit) and with the least-infeasible forces (the default, relax=True).
    infeasible = {}
    for method, (_, cone) in METHODS.items():
        feasible_median = float(np.median(timings[method][1]) * us)
        row = {"n": len(rejected), "feasible solve() median us": feasible_median}
        for relax in (False, True) if cone == "pyramid" else (True,):
            sols, call_t = [], []
            for i in rejected:
                t = time.perf_counter()
                kw = {} if relax else {"relax": False}
                sols.append(optimisers[(method, i["n"])].solve(i["G"], i["J"], i["w"], i["mu"], i["tau_max"], **kw))
                call_t.append(time.perf_counter() - t)
            tag = "relaxed" if relax else "reported"
            row[f"{tag} infeasible"] = int(sum(s.status == "infeasible" and not s.feasible for s in sols))
            row[f"{tag} optimal"] = int(sum(s.status == "optimal" and s.feasible for s in sols))
            med = float(np.median(call_t) * us) if call_t else float("nan")
            row[f"{tag} solve() median us"] = med
            row[f"{tag} / feasible"] = med / feasible_median
        infeasible[method] = row
    cols = [
        "method",
        "solver",
        "solver median us",
        "solver p95 us",
        "solve() median us",
        "solve() p95 us",
        "max rel gap",
        "median rel gap",
        "optimal",
        "fallbacks",
    ]
    if any("cvxpy median us" in r for r in rows):
        cols.append("cvxpy median us")
    print(f"\nreference: {reference}; {len(instances)} instances, 4-5 contacts, {N_EDGES}-edge pyramids\n")
    print(format_table(rows, cols))
    print(f"\ninstances whose pyramid LP is infeasible (drawn and set aside): {len(rejected)}")
    print("(the exact cones contain the pyramids: some of these are feasible for socp / socp_qp)\n")
    inf_cols = ["method", "n", "feasible solve() median us", "reported infeasible", "reported solve() median us"]
    inf_cols += ["reported / feasible", "relaxed infeasible", "relaxed optimal", "relaxed solve() median us"]
    inf_cols += ["relaxed / feasible"]
    print(format_table([{"method": m, **v} for m, v in infeasible.items()], inf_cols))
    path = write_json(
        "force_qp",
        {
            "reference": reference,
            "n_instances": len(instances),
            "n_drawn": tried,
            "n_edges": N_EDGES,
            "targets": {
                "qp_median_us": 30,
                "qp_p95_us": 60,
                "lp_median_us": 45,
                "max_rel_gap": 1e-6,
                "infeasible_reported_over_feasible": 3.0,
            },
            "results": records,
            "infeasible": infeasible,
        },
    )
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
