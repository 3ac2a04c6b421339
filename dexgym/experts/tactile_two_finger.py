"""Seed 004's reactive tactile manipulation (Algorithm 1) as an expert for the two-finger tasks.

The expert is the paper's robot: it reads **only the joint angles and the tactile pads** of the
observation (plus the task's command in ``obs["goal"]``), and knows only its own hand (the DH rows
and the pad geometry). It never reads the object model, the simulator state or ``info``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from dexgym.experts.base import ExpertBase, register_expert
from dexgym.sdh2.hand import DEG
from dexgym.sdh2.indices import contact_angles, grasp_quality_index, hand_configuration_index, orientation_index
from dexgym.sdh2.pad import TEXEL_MASK, row_centres_m
from dexgym.sdh2.planar import PlanarHand
from dexgym.sdh2.scene import PAD_STIFFNESS_N_PER_M

STRATEGIES = ("hc", "gq", "oe")
STOP_REASONS = ("optimal", "no_improvement", "friction", "workspace")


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


@register_expert(
    "tactile_two_finger",
    ("dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0"),
    "seed 004 Algorithm 1: tactile + kinematic manipulation of unknown objects (I_hc, I_gq, I_oe and combinations)",
)
class TactileTwoFingerExpert(ExpertBase):
    """Reactive tactile manipulation of an unknown object with two fingers (seed 004, Algorithm 1).

    Reads: ``obs["joint_pos"]`` (measured joint angles), ``obs["tactile"]`` (texel forces) and
    ``obs["goal"]`` (gamma_d for Rotate, the index weights for Regrasp). It does **not** read the
    object (shape, pose, mass, friction), the simulator or ``info``; what it knows is the hand's own
    kinematics and pad geometry. Position control only.

    Per step (one step = one iteration k of Algorithm 1):

    1. *Blind grasp* (lines 2-4), while the mean pad force F_k is below F_d or a pad does not touch:
       close both fingers along the predefined path (1 deg/step until a pad touches, then 0.05 deg/step,
       about 0.1 N/step). From an environment's own blind grasp this takes at most a step or two.
    2. *State* (lines 6-7): per pad the force-weighted barycentre of the active texels (the contact
       point, mapped onto the pad surface), the pad total F_i, ``F_k = (F_1 + F_2)/2`` (eq. 2); the
       contact points C_i and inward normals by forward kinematics with the contact fixed on the pad
       (the virtual link of fig. 1); ``d_k = |C_1 C_2|`` (eq. 1); the contact angles beta_i (eqs. 12-13).
    3. *Orientation estimate* (section 3.3.2): the object turns with the finger material points at the
       contacts. If they do not slip, ``omega (C_2 - C_1)^perp = u_2 - u_1`` for any object shape,
       so each iteration adds ``dgamma = (C_2 - C_1) x (du_2 - du_1) / d^2`` with ``du_i`` the
       displacement of the pad point at the contact between the last two measured configurations
       (midpoint rule). This is the exact no-slip form of eqs. 17-18, which approximate it for circular
       fingertips; it uses only joint angles and tactile contact points.
    4. *Strategy* (line 8, section 3): the virtual configuration ``Q* = Q_k + sum_j w_j dQ_j`` (eq. 25)
       with, in degrees as the paper (steps of at most 1 deg),

       * ``hc``: ``dQ = tanh(|Q0 - Q|) / |Q0 - Q| (Q0 - Q)`` (eq. 10);
       * ``gq``: ``dQ = -1/2 sum_i tanh(beta_i) grad beta_i / |grad beta_i|`` (eq. 15; the minus makes it a
         descent of |beta_i|, which the printed equation leaves to the sign convention; the gradient is
         by central differences with the contacts fixed on the pads);
       * ``oe``: the contacts moved on the circle of diameter d_k about their midpoint R_k (eqs. 19-22)
         by ``tanh(gamma_d - gamma_k) dgamma`` (eq. 23, read with the set-point error: as printed,
         ``tanh(gamma_k)``, it would never start from gamma = 0), turned into ``dQ`` by inverse kinematics.

       Then ``C*_i = FK(Q*)``.
    5. *Force regulation* (lines 10-12): ``d_{k+1} = d_k + dd`` (eq. 3) with ``e = F_k - F_d`` and
       ``dd = 2 lambda (e - e^2)`` for ``e <= 0``, ``lambda e`` for ``e > 0`` (eq. 4: the printed
       ``e + e^2`` would change sign at e = -1 and open the grasp when it is weakest, against the stated
       intent -- a larger gain the larger the force deficit; ``e - e^2`` keeps that intent). When a pad
       saturates (some texel at full scale, the reading under-estimates the force) a deficit is not
       chased (``dd = 0``), as section 4.1 advises. ``|dd|`` is bounded by ``max_dd_m`` (3 mm), a
       safety bound the paper does not state. Targets ``C_i = R + (d_{k+1}/2) delta_i`` (eq. 5) with R
       and delta_i from C*; joints by inverse kinematics (branch nearest Q*).
    6. *Stop* (line 13), then hold the last command: ``optimal`` -- the index reaches its optimum
       (within ``tolerances``); ``no_improvement`` -- no new best for ``patience`` iterations;
       ``friction`` -- at the targets a predicted |beta_i| would reach ``atan(mu)`` (with
       ``allow_recovery``, only if it also grows, so that a blind grasp that starts outside the cone
       can be improved; off by default, as the paper: the real friction is unknown);
       ``workspace`` -- the targets are unreachable or outside the joint limits.

    A change of ``obs["goal"]`` (a new set-point or new weights) starts a new run from the current
    grasp, with gamma_i = the current estimate (eq. 16); :meth:`begin` does it programmatically.

    Args:
        env: a ``TactileRotate-v0`` or ``TactileRegrasp-v0`` environment (position control, tactile obs).
        strategy: ``None`` (from the task: ``oe`` for Rotate; the goal's weights of ``hc``/``gq`` for
            Regrasp), one of ``hc``, ``gq``, ``oe``, or a dict of weights, e.g. ``{"hc": .5, "gq": .5}``.
        grip_force_n: F_d (N). mu: friction coefficient used in the computation (seed 004: 0.4).
        lam_m_per_n: lambda of eq. 4 (m/N; 0.25 mm). dgamma_rad: the orientation step (0.25 deg).
        q0_rad: the desired configuration Q0 (rad). patience: N of the no-improvement stop (10).
        tolerances: index values counted optimal, per strategy (``hc`` 1e-4, ``gq`` 0.2 deg, ``oe`` 0.01).
        max_dd_m: bound on |dd| per iteration (m).
        pad_stiffness_n_per_m: the stiffness of the hand's pad rubber; a pad reading F_i is taken to
            press it in by ``F_i / stiffness`` (contact points lie on the compressed surface).
        substeps: integration steps of the orientation estimate between two measurements.
        grasp_fraction: the blind grasp ends at ``F_k >= grasp_fraction * F_d``.
        allow_recovery: let the friction stop pass moves that bring a predicted |beta_i| back towards
            the cone (see step 6).
    """

    def __init__(
        self,
        env: gym.Env,
        strategy: str | Mapping[str, float] | None = None,
        grip_force_n: float = 5.0,
        mu: float = 0.4,
        lam_m_per_n: float = 0.25e-3,
        dgamma_rad: float = 0.25 * DEG,
        q0_rad: tuple[float, ...] = (-45 * DEG, 45 * DEG, -45 * DEG, 45 * DEG),
        patience: int = 10,
        tolerances: Mapping[str, float] | None = None,
        max_dd_m: float = 3e-3,
        pad_stiffness_n_per_m: float = PAD_STIFFNESS_N_PER_M,
        substeps: int = 4,
        grasp_fraction: float = 1.0,
        allow_recovery: bool = False,
    ) -> None:
        super().__init__(env)
        u = self.unwrapped
        if getattr(u, "control", None) != "position":
            raise ValueError(
                f"tactile_two_finger needs control='position' (seed 004's hand is position-controlled), "
                f"got control={getattr(u, 'control', None)!r}"
            )
        if "tactile" not in getattr(u, "obs_mode", ""):
            raise ValueError(
                f"tactile_two_finger reads the tactile pads: obs_mode must include 'tactile', got {u.obs_mode!r}"
            )
        for key, value in (("grip_force_n", grip_force_n), ("mu", mu), ("lam_m_per_n", lam_m_per_n)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{key}={value!r} must be positive")
        if not (isinstance(patience, int) and patience >= 1):
            raise ValueError(f"patience={patience!r} must be a positive integer")
        self.task = "rotate" if hasattr(u, "set_gamma_d") else "regrasp"
        self.fixed_strategy = None if strategy is None else self._parse_strategy(strategy)
        self.grip_force_n, self.mu = float(grip_force_n), float(mu)
        self.alpha = math.atan(self.mu)  # friction cone half-angle
        self.lam, self.dgamma = float(lam_m_per_n), float(dgamma_rad)
        self.q0 = np.asarray(q0_rad, dtype=float)
        self.patience = patience
        self.tolerances = {"hc": 1e-4, "gq": 0.2 * DEG, "oe": 0.01} | dict(tolerances or {})
        self.max_dd = float(max_dd_m)
        self.pad_stiffness = float(pad_stiffness_n_per_m)
        self.substeps = int(substeps)
        self.grasp_fraction = float(grasp_fraction)
        self.allow_recovery = bool(allow_recovery)
        self.planar = PlanarHand(u.hand)
        self.q_min, self.q_max = self.planar.q_min, self.planar.q_max
        path = u.hand.close_pose - u.hand.open_pose
        self.closing = path / np.linalg.norm(path)
        self._rows = row_centres_m()
        self._mask = TEXEL_MASK
        self._threshold_n = 0.005
        self._contact_n = 0.05
        # texels count above the sensor's noise: only those reading over 3 noise standard deviations (the
        # pads' datasheet noise, TactileOptions.noise_std_n; 0 for a noise-free sensor), so that the noise of
        # the untouched texels neither fakes a contact nor drags the barycentre to the pad's middle
        self._floor_n = 3.0 * float(u.tactile_options.noise_std_n)
        self.reset()

    # ------------------------------------------------------------------ configuration
    @staticmethod
    def _parse_strategy(strategy: str | Mapping[str, float]) -> dict[str, float]:
        if isinstance(strategy, str):
            if strategy not in STRATEGIES:
                raise ValueError(
                    f"strategy={strategy!r} is not a strategy; expected one of {list(STRATEGIES)} or a dict"
                )
            return {strategy: 1.0}
        weights = {k: float(v) for k, v in dict(strategy).items()}
        unknown = set(weights) - set(STRATEGIES)
        if unknown or not weights or any(v < 0 for v in weights.values()) or sum(weights.values()) <= 0:
            raise ValueError(
                f"strategy={strategy!r} must map some of {list(STRATEGIES)} to non-negative weights with a positive sum"
            )
        total = sum(weights.values())
        return {k: v / total for k, v in weights.items() if v > 0}  # eq. 25: the weights sum to 1

    def _strategy_from_goal(self, goal: np.ndarray) -> dict[str, float]:
        if self.fixed_strategy is not None:
            return self.fixed_strategy
        if self.task == "rotate":
            return {"oe": 1.0}
        return self._parse_strategy({"hc": float(goal[0]), "gq": float(goal[1])})

    # ------------------------------------------------------------------ episode state
    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.phase = "blind_grasp"
        self.k = 0
        self.gamma = 0.0
        self._goal: np.ndarray | None = None
        self._prev: tuple[np.ndarray, np.ndarray] | None = None
        self._q_cmd: np.ndarray | None = None
        self._begin_run(None, np.zeros(1))

    def begin(self, strategy: str | Mapping[str, float] | None = None, gamma_d: float | None = None) -> None:
        """Start a new manipulation run from the current grasp (as a change of set-point does)."""
        if strategy is not None:
            self.fixed_strategy = self._parse_strategy(strategy)
        goal = self._goal if self._goal is not None else np.zeros(1)
        if gamma_d is not None:
            goal = np.array([gamma_d])
        self._begin_run(self.fixed_strategy, goal)

    def _begin_run(self, strategy: dict[str, float] | None, goal: np.ndarray) -> None:
        self.strategy = strategy or {"oe": 1.0}
        self.gamma_d = float(goal[0]) if self.task == "rotate" else 0.0
        self.gamma_i = self.gamma
        self.run_k = 0
        self.best = math.inf
        self.since_best = 0
        self.stop_reason: str | None = None

    # ------------------------------------------------------------------ perception
    def _parse_obs(self, obs: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not isinstance(obs, Mapping):
            obs = gym.spaces.unflatten(self.unwrapped.dict_observation_space, np.asarray(obs, dtype=np.float64))
        return (
            np.asarray(obs["joint_pos"], dtype=float),
            np.asarray(obs["tactile"], dtype=float),
            np.asarray(obs["goal"], dtype=float),
        )

    def contacts_from_tactile(self, tactile: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pad: total force F_i (N), barycentre s_i of the active texels (m), in contact, saturated."""
        raw = np.where(self._mask, tactile, 0.0)
        t = np.where(raw > self._floor_n, raw, 0.0) if self._floor_n > 0 else raw
        active = t > self._threshold_n
        f = np.where(active, t, 0.0)
        rows = f.sum(axis=2)
        total = rows.sum(axis=1)
        touching = total > self._contact_n
        s = np.where(touching, rows @ self._rows / np.maximum(total, 1e-12), 0.0)
        full = self.unwrapped.tactile_options.full_scale_n
        saturated = (raw >= 0.999 * full).any(axis=(1, 2))
        return total, s, touching, saturated

    # ------------------------------------------------------------------ the algorithm
    def act(self, obs: Any, info: dict[str, Any] | None = None) -> np.ndarray:
        t0 = time.perf_counter()
        q, tactile, goal = self._parse_obs(obs)
        forces, s, touching, saturated = self.contacts_from_tactile(tactile)
        f_k = float(forces.mean())  # eq. 2
        if self._q_cmd is None:
            self._q_cmd = q.copy()
        if self._goal is None or not np.array_equal(goal, self._goal):
            self._goal = goal.copy()
            self._begin_run(self._strategy_from_goal(goal), goal)  # a new command: a new run (gamma_i = gamma)
        diag: dict[str, Any] = {"F_k": f_k, "touching": touching.copy()}
        if self.phase == "blind_grasp":
            if f_k >= self.grasp_fraction * self.grip_force_n and touching.all():
                self.phase = "manipulate"
                self.gamma, self.gamma_i = 0.0, 0.0
                self._prev = None
                self._begin_run(self._strategy_from_goal(goal), goal)
            else:  # Algorithm 1, lines 2-4: close the fingers along the predefined path
                step = (0.05 if touching.any() else 1.0) * DEG
                self._q_cmd = np.clip(self._q_cmd + step * self.closing, self.q_min, self.q_max)
        if self.phase == "manipulate":
            self._iterate(q, s, forces, saturated, touching, diag)
        self.k += 1
        diag.update(
            {
                "iteration": self.run_k,
                "phase": self.phase,
                "strategy": dict(self.strategy),
                "stop_reason": self.stop_reason,
                "gamma_est": self.gamma,
                "gamma_d": self.gamma_d,
                "solve_time_s": time.perf_counter() - t0,
                "status": "ok" if self.stop_reason is None else "none",
            }
        )
        self.diagnostics = diag
        return self.unwrapped.joint_targets_to_action(self._q_cmd)

    def _indices(self, q: np.ndarray, beta: np.ndarray) -> dict[str, float]:
        return {
            "hc": hand_configuration_index(q, self.q0, self.q_min, self.q_max),
            "gq": grasp_quality_index(beta),
            "oe": orientation_index(self.gamma_d, self.gamma, self.gamma_i),
        }

    def _iterate(
        self,
        q: np.ndarray,
        s: np.ndarray,
        forces: np.ndarray,
        saturated: np.ndarray,
        touching: np.ndarray,
        diag: dict[str, Any],
    ) -> None:
        ph = self.planar
        if not touching.all():  # a pad lost the object: keep estimating nothing, hold and report
            diag.update({"lost_contact": True})
            return
        comp = forces / self.pad_stiffness  # the rubber layer's compression (m): the hand's own pads
        c, n = ph.contacts(q, s, comp)  # virtual links: contact points and inward normals (fig. 1)
        d_k = float(np.linalg.norm(c[1] - c[0]))  # eq. 1
        if self._prev is not None:  # orientation estimate (section 3.3.2, exact no-slip form)
            self.gamma += self._rotation_increment(*self._prev, q, s, comp)
        self._prev = (q.copy(), s.copy(), comp.copy())
        beta = contact_angles(c, n)  # eqs. 12-13
        idx = self._indices(q, beta)
        index = sum(w * idx[j] for j, w in self.strategy.items())  # eq. 24
        diag.update(
            {
                "I_hc": idx["hc"],
                "I_gq": idx["gq"],
                "I_oe": idx["oe"],
                "index": index,
                "beta_est": beta.copy(),
                "d_m": d_k,
                "contact_s_m": s.copy(),
            }
        )
        if self.stop_reason is not None:
            return
        # Stop conditions on the index (line 13): optimal, or no improvement for `patience` iterations.
        optimal = all(idx[j] <= self.tolerances[j] for j in self.strategy)
        if not math.isfinite(self.best) or index < self.best - (1e-3 * self.best + 1e-9):
            self.best, self.since_best = index, 0
        else:
            self.since_best += 1
        if optimal:
            self.stop_reason = "optimal"
            return
        if self.since_best >= self.patience:
            self.stop_reason = "no_improvement"
            return
        # Virtual configuration Q* (eqs. 7-10, 14-15, 19-23, 25).
        dq = np.zeros(4)
        for name, w in self.strategy.items():
            step = getattr(self, f"_step_{name}")(q, s, comp, c, beta)
            if step is None:
                self.stop_reason = "workspace"
                return
            dq += w * step
        q_star = q + dq
        c_star, _ = ph.contacts(q_star, s, comp)
        r = 0.5 * (c_star[0] + c_star[1])
        delta = c_star - r
        delta /= np.linalg.norm(delta, axis=1, keepdims=True)
        # Grasp-force regulation through the contact distance (eqs. 3-4), targets (eq. 5), IK.
        e = float(forces.mean()) - self.grip_force_n
        dd = distance_step(e, self.lam)
        if e < 0 and saturated.any():
            dd = 0.0  # the reading under-estimates a saturated pad: do not push for more (section 4.1)
        dd = float(np.clip(dd, -self.max_dd, self.max_dd))
        d_next = d_k + dd
        targets = r + 0.5 * d_next * delta
        q_next = ph.ik(targets, s, q_star, comp)
        diag.update({"dd_m": dd, "e_n": e})
        if q_next is None:
            self.stop_reason = "workspace"
            return
        # Friction stop: the grasp expected at the targets must stay inside the friction cones.
        _, n_next = ph.contacts(q_next, s, comp)
        beta_next = contact_angles(targets, n_next)
        diag["beta_next"] = beta_next.copy()
        outside = np.abs(beta_next) >= self.alpha
        if self.allow_recovery:  # moving towards the cone from outside it is allowed
            outside &= np.abs(beta_next) > np.abs(beta) - 1e-9
        if outside.any():
            self.stop_reason = "friction"
            return
        self._q_cmd = q_next
        self.run_k += 1

    # -- strategies: joint steps in rad (their magnitudes are set in degrees, as the paper)
    def _rotation_increment(
        self, q0: np.ndarray, s0: np.ndarray, c0: np.ndarray, q1: np.ndarray, s1: np.ndarray, c1: np.ndarray
    ) -> float:
        """Object rotation (rad) between two measured states, if the contacts do not slip.

        The rate ``omega = (C_2 - C_1) x (u_2 - u_1) / |C_2 - C_1|^2`` integrated along the straight
        path between the two states (joints, contact positions and compressions interpolated) in
        ``substeps`` midpoint steps.
        """
        total = 0.0
        n = self.substeps
        for j in range(n):
            ta, tb, tm = j / n, (j + 1) / n, (j + 0.5) / n
            sm, cm = s0 + tm * (s1 - s0), c0 + tm * (c1 - c0)
            pa, _ = self.planar.contacts(q0 + ta * (q1 - q0), sm, cm)
            pb, _ = self.planar.contacts(q0 + tb * (q1 - q0), sm, cm)
            du = pb - pa
            v = 0.5 * ((pa[1] - pa[0]) + (pb[1] - pb[0]))
            total += _cross(v, du[1] - du[0]) / float(v @ v)
        return total

    def _step_hc(self, q: np.ndarray, s: np.ndarray, comp: np.ndarray, c: np.ndarray, beta: np.ndarray) -> np.ndarray:
        diff = (self.q0 - q) / DEG
        norm = float(np.linalg.norm(diff))
        if norm < 1e-9:
            return np.zeros(4)
        return math.tanh(norm) / norm * diff * DEG  # eq. 10

    def _step_gq(self, q: np.ndarray, s: np.ndarray, comp: np.ndarray, c: np.ndarray, beta: np.ndarray) -> np.ndarray:
        h = 1e-4
        grad = np.zeros((2, 4))
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = h
            cp, np_ = self.planar.contacts(q + dq, s, comp)
            cm, nm = self.planar.contacts(q - dq, s, comp)
            grad[:, j] = (contact_angles(cp, np_) - contact_angles(cm, nm)) / (2 * h)
        step = np.zeros(4)
        for i in range(2):
            g = float(np.linalg.norm(grad[i]))
            if g > 1e-12:
                step -= 0.5 * math.tanh(beta[i] / DEG) * grad[i] / g  # eq. 15, descent of |beta_i|
        return step * DEG

    def _step_oe(
        self, q: np.ndarray, s: np.ndarray, comp: np.ndarray, c: np.ndarray, beta: np.ndarray
    ) -> np.ndarray | None:
        step = math.tanh((self.gamma_d - self.gamma) / DEG) * self.dgamma  # eq. 23
        r = 0.5 * (c[0] + c[1])  # R_k
        v = c[1] - c[0]
        half = 0.5 * float(np.linalg.norm(v))
        ang = math.atan2(v[1], v[0]) + step
        u = np.array([math.cos(ang), math.sin(ang)])
        c_star = np.stack([r - half * u, r + half * u])  # eqs. 19-22, on the circle of diameter d_k
        q_star = self.planar.ik(c_star, s, q, comp)
        return None if q_star is None else q_star - q
