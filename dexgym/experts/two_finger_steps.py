"""Seed 004's index steps on the planar hand model: what :class:`~dexgym.experts.tactile_two_finger.
TactileTwoFingerExpert` moves by.

Each strategy turns the current measured grasp (joints ``q``, contact positions on the pads ``s``, the pads'
compressions ``comp``) into a joint step towards its *virtual configuration* Q* (Algorithm 1, line 9):

* ``hc`` -- the hand configuration index I_hc (eq. 6) by the bounded law of eq. 10;
* ``gq`` -- the grasp quality index I_gq (eq. 11) by eq. 15's descent of each |beta_i|;
* ``oe`` -- the orientation error I_oe (eq. 16): the contacts turned about their midpoint on the circle of
  diameter d_k (eqs. 19-23);

with the rate (index units per rad of step) at which each lowers its own index, which eq. 25's weighting
(:func:`combine`) reads; :func:`descent_step` is the combined strategy's majorise-minimise step of I_cq (eq. 24).
The derivatives are taken on the hand's own model with the contacts fixed on the pads (the virtual links of
fig. 1); :func:`rotation_increment` is the object's turn between two measured states if the contacts roll
without slipping. Joint steps are in rad; their sizes are set in degrees, as the paper does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from dexgym.experts.two_finger_rolling import RollingContacts
from dexgym.sdh2.hand import DEG
from dexgym.sdh2.indices import contact_angles
from dexgym.sdh2.planar import PlanarHand

STRATEGIES = ("hc", "gq", "oe")
COMBINATIONS = ("descent", "sensitivity", "paper")

#: central-difference step of the kinematic derivatives (rad)
_H = 1e-4


def distance_step(e_n: float, lam_m_per_n: float) -> float:
    """Change of the contact distance (m) for a force error ``e = F_k - F_d`` (N) (seed 004, eq. 4).

    ``2 lambda (e - e^2)`` for ``e <= 0`` (the paper prints ``e + e^2``, which changes sign at e = -1 and
    would open the grasp when it is weakest; ``e - e^2`` keeps its stated intent: a larger gain, the
    larger the deficit), ``lambda e`` for ``e > 0``. Negative: close; positive: open.
    """
    if e_n <= 0:
        return 2.0 * lam_m_per_n * (e_n - e_n * e_n)
    return lam_m_per_n * e_n


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


# ---------------------------------------------------------------------- derivatives on the hand's model
def distance_gradient(planar: PlanarHand, q: np.ndarray, s: np.ndarray, comp: np.ndarray) -> np.ndarray:
    """(4,) d d_k / d q with the contacts fixed on the pads (central differences)."""
    out = np.zeros(4)
    for j in range(4):
        dq = np.zeros(4)
        dq[j] = _H
        cp, _ = planar.contacts(q + dq, s, comp)
        cm, _ = planar.contacts(q - dq, s, comp)
        out[j] = (np.linalg.norm(cp[1] - cp[0]) - np.linalg.norm(cm[1] - cm[0])) / (2 * _H)
    return out


def beta_jacobian(
    planar: PlanarHand, q: np.ndarray, s: np.ndarray, comp: np.ndarray, rolling: RollingContacts | None = None
) -> np.ndarray:
    """(2, 4) d beta_i / d q (rad/rad) by central differences: the contacts fixed on the pads (seed 004's virtual
    links), or rolled along them by ``rolling``'s radii (:mod:`dexgym.experts.two_finger_rolling`)."""
    grad = np.zeros((2, 4))
    for j in range(4):
        dq = np.zeros(4)
        dq[j] = _H
        if rolling is None:
            cp, np_ = planar.contacts(q + dq, s, comp)
            cm, nm = planar.contacts(q - dq, s, comp)
        else:
            cp, np_ = rolling.contacts(planar, q, s, comp, q + dq)
            cm, nm = rolling.contacts(planar, q, s, comp, q - dq)
        grad[:, j] = (contact_angles(cp, np_) - contact_angles(cm, nm)) / (2 * _H)
    return grad


def along_grasp(step: np.ndarray, grad_d: np.ndarray) -> np.ndarray:
    """``step`` without its change of the contact distance, kept as long (the ``tangent_steps`` option)."""
    g2 = float(grad_d @ grad_d)
    norm = float(np.linalg.norm(step))
    if g2 < 1e-12 or norm < 1e-12:
        return step
    out = step - (grad_d @ step) / g2 * grad_d
    out_norm = float(np.linalg.norm(out))
    return out * (norm / out_norm) if out_norm > 1e-3 * norm else step


def rotation_increment(
    planar: PlanarHand,
    q0: np.ndarray,
    s0: np.ndarray,
    c0: np.ndarray,
    q1: np.ndarray,
    s1: np.ndarray,
    c1: np.ndarray,
    substeps: int,
) -> float:
    """Object rotation (rad) between two measured states, if the contacts do not slip.

    The rate ``omega = (C_2 - C_1) x (u_2 - u_1) / |C_2 - C_1|^2`` integrated along the straight
    path between the two states (joints, contact positions and compressions interpolated) in
    ``substeps`` midpoint steps. ``u_i`` is the velocity of the pad's surface material at the contact:
    the finger's motion and the rubber layer's, which slides along the pad frame's x (on the pad's
    curved part that has a component along the surface: a pad unloading from 5 to 2.5 N turns an
    object held 15 deg up the curve by about 0.3 deg).
    """
    total = 0.0
    n = substeps
    for j in range(n):
        ta, tb, tm = j / n, (j + 1) / n, (j + 0.5) / n
        sm = s0 + tm * (s1 - s0)
        pa, _ = planar.contacts(q0 + ta * (q1 - q0), sm, c0 + ta * (c1 - c0))
        pb, _ = planar.contacts(q0 + tb * (q1 - q0), sm, c0 + tb * (c1 - c0))
        du = pb - pa
        v = 0.5 * ((pa[1] - pa[0]) + (pb[1] - pb[0]))
        total += _cross(v, du[1] - du[0]) / float(v @ v)
    return total


def ik_in_reach(
    planar: PlanarHand,
    targets: np.ndarray,
    s: np.ndarray,
    q_ref: np.ndarray,
    comp: np.ndarray,
    max_shift_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Joints (4,) putting the pad points at ``s`` on ``targets`` (2, 2), and the targets used.

    Where a target is out of its finger's reach (the finger stretched: a disc rolled along a pad turns by the
    fingers' reach, not its friction), both targets are carried towards that finger by at most
    ``max_shift_m`` (:meth:`~dexgym.sdh2.planar.PlanarHand.reach_shift`); 0 keeps seed 004's behaviour, a
    workspace stop there. None where no joints are found.
    """
    q = planar.ik(targets, s, q_ref, comp)
    if q is not None:
        return q, targets
    if max_shift_m <= 0.0:
        return None
    shift = planar.reach_shift(targets, s, comp, max_shift_m=max_shift_m)
    if shift is None:
        return None
    moved = targets + shift
    q = planar.ik(moved, s, q_ref, comp)
    return None if q is None else (q, moved)


# ---------------------------------------------------------------------- the strategies' steps
def step_hc(q: np.ndarray, q0: np.ndarray, q_min: np.ndarray, q_max: np.ndarray) -> tuple[np.ndarray, float]:
    """``hc``: the step of eq. 10 towards Q0 (at most 1 deg) and the rate at which it lowers I_hc."""
    diff = (q0 - q) / DEG
    norm = float(np.linalg.norm(diff))
    grad = 2.0 * (q - q0) / (q_max - q_min) ** 2  # d I_hc / d q (eq. 6), per rad
    if norm < 1e-9:
        return np.zeros(4), 0.0
    step = math.tanh(norm) / norm * diff * DEG  # eq. 10
    return step, float(-grad @ step / np.linalg.norm(step))


def step_gq(
    planar: PlanarHand, q: np.ndarray, s: np.ndarray, comp: np.ndarray, beta: np.ndarray
) -> tuple[np.ndarray, float]:
    """``gq``: eq. 15's descent of each |beta_i| (at most 1 deg) and the rate at which it lowers I_gq."""
    grad = beta_jacobian(planar, q, s, comp)
    step = np.zeros(4)
    for i in range(2):
        g = float(np.linalg.norm(grad[i]))
        if g > 1e-12:
            step -= 0.5 * math.tanh(beta[i] / DEG) * grad[i] / g  # eq. 15, descent of |beta_i|
    step *= DEG
    norm = float(np.linalg.norm(step))
    grad_index = 0.5 * (np.sign(beta) @ grad)  # d I_gq / d q (eq. 11), per rad
    return step, (float(-grad_index @ step / norm) if norm > 1e-12 else 0.0)


def step_oe(
    planar: PlanarHand,
    q: np.ndarray,
    s: np.ndarray,
    comp: np.ndarray,
    c: np.ndarray,
    gamma_d: float,
    gamma: float,
    gamma_i: float,
    dgamma: float,
    max_shift_m: float = 0.0,
) -> tuple[np.ndarray, float] | None:
    """``oe``: the contacts ``c`` turned about their midpoint by ``tanh((gamma_d - gamma) / 1 deg) dgamma`` on
    the circle of diameter d_k (eqs. 19-23), the joints by the hand's inverse kinematics (:func:`ik_in_reach`:
    the turned contacts carried by at most ``max_shift_m`` into a stretched finger's reach); with the rate at
    which it lowers I_oe. None where the inverse kinematics finds no joints."""
    step = math.tanh((gamma_d - gamma) / DEG) * dgamma  # eq. 23
    r = 0.5 * (c[0] + c[1])  # R_k
    v = c[1] - c[0]
    half = 0.5 * float(np.linalg.norm(v))
    ang = math.atan2(v[1], v[0]) + step
    u = np.array([math.cos(ang), math.sin(ang)])
    c_star = np.stack([r - half * u, r + half * u])  # eqs. 19-22, on the circle of diameter d_k
    solved = ik_in_reach(planar, c_star, s, q, comp, max_shift_m)
    if solved is None:
        return None
    dq = solved[0] - q
    norm = float(np.linalg.norm(dq))
    den = abs(gamma_d - gamma_i)
    rate = abs(step) / den / norm if norm > 1e-12 and den > 1e-12 else 0.0  # d I_oe per rad of the step
    return dq, rate


def descent_step(
    planar: PlanarHand,
    q: np.ndarray,
    s: np.ndarray,
    comp: np.ndarray,
    beta: np.ndarray,
    grad_d: np.ndarray,
    weights: Mapping[str, float],
    q0: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    tol_gq: float,
    rolling: RollingContacts | None = None,
) -> np.ndarray:
    """One majorise-minimise step of I_cq = w_hc I_hc + w_gq I_gq (eq. 24) on the hand's model.

    I_hc (eq. 6) is quadratic in q; each |beta_i| of I_gq (eq. 11) is majorised at the current
    angle by ``(beta_i + J_i dq)^2 / (2 b_i) + b_i / 2`` with ``b_i = max(|beta_i|, tol_gq)`` and
    ``J_i = d beta_i / d q`` (:func:`beta_jacobian`, the contacts rolled by ``rolling`` where given); the
    quadratic is minimised with the contact distance kept to first order (``grad_d . dq = 0``, eq. 4 regulates
    it) and the step bounded to 1 deg (the paper's step). The minimiser lowers the model's I_cq whenever the
    current grasp is not a stationary point of it, and moves along the grasps as good as the
    current one where the contact angles are already small.
    """
    w_hc, w_gq = weights.get("hc", 0.0), weights.get("gq", 0.0)
    jac = beta_jacobian(planar, q, s, comp, rolling)
    r = q_max - q_min
    b = np.maximum(np.abs(beta), tol_gq)
    hess = 2.0 * w_hc * np.diag(1.0 / r**2) + 0.5 * w_gq * (jac.T / b) @ jac + 1e-9 * np.eye(4)
    grad = 2.0 * w_hc * (q - q0) / r**2 + 0.5 * w_gq * jac.T @ (beta / b)
    kkt = np.zeros((5, 5))
    kkt[:4, :4], kkt[:4, 4], kkt[4, :4] = hess, grad_d, grad_d
    try:
        dq = np.linalg.solve(kkt, np.concatenate([-grad, [0.0]]))[:4]
    except np.linalg.LinAlgError:
        dq = -np.linalg.lstsq(hess, grad, rcond=None)[0]
    norm = float(np.linalg.norm(dq))
    return dq * (DEG / norm) if norm > DEG else dq


def combine(strategy: Mapping[str, float], rates: Mapping[str, float], combination: str) -> dict[str, float]:
    """The weights of eq. 25 for one step: the strategy's own weights (``paper``, or a single index), else each
    weight scaled by its step's rate of progress and normalised (``sensitivity``)."""
    if combination == "paper" or len(strategy) == 1:
        return dict(strategy)
    scaled = {j: strategy[j] * max(rates[j], 0.0) for j in strategy}
    total = sum(scaled.values())
    if total <= 1e-12:
        return dict(strategy)
    return {j: v / total for j, v in scaled.items()}
