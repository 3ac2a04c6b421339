"""HoldForce-v0's task on arrays: the disturbance schedule, the grip-error window, success, reward terms, info.

One definition for both envs: :class:`~dexgym.envs.hold_force.HoldForceEnv` runs it with N = 1 and the native
vector env (:class:`~dexgym.vector.tasks.HoldForceVectorEnv`) with N simulations. The task owns no simulator:
:meth:`HoldForceTask.schedule` says what the disturbances set before a step (object mass factors, gravity in the
hand's frame, the force on the object) and the env writes it into its model and data; the other hooks are given
what they read (displacement, grip force, action). Each episode's draw (a
:class:`DrawnDisturbances`, drawn by the single env from its generator) is loaded into
the arrays by :meth:`HoldForceTask.start_row`. Its state has a public :meth:`~HoldForceTask.capture` /
:meth:`~HoldForceTask.restore` per simulation. See :class:`~dexgym.envs.hold_force.HoldForceEnv` for the spec.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from dexgym.envs.array_task import ArrayTask
from dexgym.envs.batch_math import row_dots


@dataclass
class DrawnDisturbances:
    """The disturbances of one episode as drawn (times in s from the episode start); :class:`HoldForceTask` loads
    them into its arrays and evaluates them there (the hand's rotation of the ``turn`` here, per simulation)."""

    mass_start_s: float = np.inf
    mass_ramp_s: float = 0.5
    mass_scale: float = 1.0
    pulses: list[tuple[float, float, np.ndarray]] = field(default_factory=list)  # (t0, t1, force world N)
    carry_amp_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    carry_freq_hz: np.ndarray = field(default_factory=lambda: np.ones(3))
    carry_phase: np.ndarray = field(default_factory=lambda: np.zeros(3))
    turn_axis_world: np.ndarray | None = None
    tilt_axis_world: np.ndarray | None = None  # the hand first tilts about this axis ...
    tilt_rad: float = 0.0  # ... by this angle ...
    tilt_s: float = 0.0  # ... over this time, then the turn schedule starts

    def rotation(self, t: float) -> np.ndarray:
        """World rotation of the hand at time t: the tilt ramp, then the turn about the tilted axis."""
        if self.turn_axis_world is None:
            return np.eye(3)
        ramp = 1.0 if self.tilt_s <= 0 else min(1.0, t / self.tilt_s)
        tilt = rotation_about(self.tilt_axis_world, ramp * self.tilt_rad)
        axis = tilt @ self.turn_axis_world
        return rotation_about(axis, self.turn_angle_at(t)) @ tilt

    turn_angles_rad: tuple[float, ...] = ()
    turn_dwell_s: float = 1.0
    turn_step_s: float = 0.0  # each pose change ramps over this time at the start of its dwell (0: at once)
    turn_rate_rad_s: float = 0.0

    def turn_angle(self, t: float) -> float:
        """The turn's angle (rad) at ``t`` s after the tilt has ended (see :meth:`turn_angle_at`)."""
        if self.turn_axis_world is None or not self.turn_angles_rad:
            return 0.0
        k = int(t // self.turn_dwell_s)
        if k < len(self.turn_angles_rad):
            target = self.turn_angles_rad[k]
            into = t - k * self.turn_dwell_s
            if k == 0 or self.turn_step_s <= 0 or into >= self.turn_step_s:
                return target
            prev = self.turn_angles_rad[k - 1]
            return prev + (into / self.turn_step_s) * (target - prev)
        return self.turn_angles_rad[-1] + self.turn_rate_rad_s * (t - len(self.turn_angles_rad) * self.turn_dwell_s)

    def turn_angle_at(self, t: float) -> float:
        """The turn's angle (rad) at episode time ``t`` (0 during the tilt)."""
        return self.turn_angle(max(0.0, t - self.tilt_s))


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` (rad) about ``axis`` (Rodrigues' formula)."""
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


#: the pulse arrays and the value of an empty pulse slot (never active, no force)
_PULSE_FILL = {"pulse_t0": np.inf, "pulse_t1": -np.inf, "pulse_f": 0.0}


@dataclass(frozen=True)
class HoldForceTaskSpec:
    """The constants of a HoldForce-v0 episode (units in the names; see ``HoldForceEnv``)."""

    dt: float
    grip_target_n: float
    slip_tolerance_m: float
    drop_distance_m: float
    grip_tolerance_n: float
    n_actions: int
    reward_weights: dict[str, float]
    gravity0: tuple[float, float, float]  #: gravity without disturbances (world, m/s^2)
    max_pulses: int  #: force pulses the arrays hold at first (widened for a draw with more)
    gravity_varies: bool  #: ``carry`` or ``turn`` is on: gravity is set every step
    turn: bool  #: ``turn`` is on: the hand's rotation is evaluated per simulation

    @property
    def error_len(self) -> int:
        """Grip errors in the trailing second the success averages (at least one)."""
        return max(1, int(round(1.0 / self.dt)))


class Schedule(NamedTuple):
    """What the disturbances set before a step, for every simulation."""

    mass_changed: np.ndarray  #: (N,) rows whose object mass factor changed this step
    mass_scale: np.ndarray  #: (N,) the object's mass scale (its mass over the model's) where it changed
    gravity: np.ndarray | None  #: (N, 3) gravity in the hand's frame (m/s^2), None when it does not vary
    force: np.ndarray | None  #: (N, 3) force on the object (world, N), None when no row has pulses
    has_pulses: np.ndarray  #: (N,) rows with force pulses (``force`` is theirs)


class HoldForceTask(ArrayTask):
    """Episode state and per-step functions of HoldForce-v0 for N simulations.

    State (per simulation): the drawn schedule as arrays (mass ramp; force pulses; carrying amplitudes,
    frequencies and phases; the draw itself, for the turn's rotation), the mass scale at the episode's start and
    the current mass factor, the trailing second of grip errors (a ring written at ``errors_written %
    error_len``, with their running sum), the last grip force and displacement, the largest displacement, and
    the last action.
    """

    state_names = (
        "mass_start", "mass_ramp", "mass_scale", "pulse_t0", "pulse_t1", "pulse_f", "n_pulses", "carry_amp",
        "carry_freq", "carry_phase", "mass_scale0", "mass_factor", "errors", "errors_written", "error_sum", "grip",
        "displacement", "max_displacement", "prev_action",
    )  # fmt: skip

    def __init__(self, spec: HoldForceTaskSpec, n: int) -> None:
        self.spec, self.n = spec, int(n)
        p = max(1, spec.max_pulses)
        self.mass_start = np.full(n, np.inf)
        self.mass_ramp = np.full(n, 0.5)
        self.mass_scale = np.ones(n)
        self.pulse_t0 = np.full((n, p), np.inf)
        self.pulse_t1 = np.full((n, p), -np.inf)
        self.pulse_f = np.zeros((n, p, 3))
        self.n_pulses = np.zeros(n, dtype=np.int64)
        self.carry_amp = np.zeros((n, 3))
        self.carry_freq = np.ones((n, 3))
        self.carry_phase = np.zeros((n, 3))
        self.drawn: list[DrawnDisturbances | None] = [None] * n
        self.mass_scale0 = np.ones(n)
        self.mass_factor = np.ones(n)
        self.errors = np.zeros((n, spec.error_len))
        self.errors_written = np.zeros(n, dtype=np.int64)
        self.error_sum = np.zeros(n)
        self.grip = np.zeros(n)
        self.displacement = np.zeros(n)
        self.max_displacement = np.zeros(n)
        self.prev_action = np.zeros((n, spec.n_actions))
        self._rows = np.arange(n)
        self._gravity0 = np.asarray(spec.gravity0, dtype=float)

    # ------------------------------------------------------------------ episode state
    def start_row(self, i: int, drawn: DrawnDisturbances, mass_scale0: float) -> None:
        """Load simulation ``i``'s drawn schedule (the clock at 0) and the object's mass scale at the start."""
        self.drawn[i] = drawn
        self.mass_start[i], self.mass_ramp[i], self.mass_scale[i] = (
            drawn.mass_start_s, drawn.mass_ramp_s, drawn.mass_scale,
        )  # fmt: skip
        k = len(drawn.pulses)
        self._widen_pulses(k)
        self.pulse_t0[i], self.pulse_t1[i], self.pulse_f[i] = np.inf, -np.inf, 0.0
        for p, (t0, t1, vec) in enumerate(drawn.pulses):
            self.pulse_t0[i, p], self.pulse_t1[i, p], self.pulse_f[i, p] = t0, t1, vec
        self.n_pulses[i] = k
        self.carry_amp[i], self.carry_freq[i], self.carry_phase[i] = (
            drawn.carry_amp_m, drawn.carry_freq_hz, drawn.carry_phase,
        )  # fmt: skip
        self.mass_scale0[i] = mass_scale0
        self.mass_factor[i] = 1.0

    def reset_row(self, i: int, grip: float, action: np.ndarray) -> None:
        """Start simulation ``i``'s measurements: grip force ``grip`` (N) now, ``action`` the last one applied."""
        self.errors[i] = 0.0
        self.errors_written[i] = 0
        self.error_sum[i] = 0.0
        self.grip[i] = grip
        self.displacement[i] = 0.0
        self.max_displacement[i] = 0.0
        self.prev_action[i] = action

    def capture(self, i: int) -> dict[str, Any]:
        """Simulation ``i``'s episode state (array copies; the draw itself by reference: it is not modified)."""
        return super().capture(i) | {"drawn": self.drawn[i]}

    def restore(self, i: int, state: dict[str, Any]) -> None:
        """Set simulation ``i``'s episode state from :meth:`capture`'s output (of this or another task)."""
        self._widen_pulses(len(state["pulse_t0"]))
        for name in self.state_names:
            value = np.asarray(state[name])
            if name in _PULSE_FILL:  # a task with fewer pulse columns: the rest are empty pulses
                row = np.full_like(getattr(self, name)[i], _PULSE_FILL[name])
                row[: len(value)] = value
                value = row
            getattr(self, name)[i] = value
        self.drawn[i] = state["drawn"]

    def _widen_pulses(self, k: int) -> None:
        """Room for ``k`` force pulses per simulation (a draw above the configured count)."""
        extra = k - self.pulse_t0.shape[1]
        if extra <= 0:
            return
        for name, fill in _PULSE_FILL.items():
            old = getattr(self, name)
            setattr(self, name, np.concatenate([old, np.full((self.n, extra, *old.shape[2:]), fill)], axis=1))

    # ------------------------------------------------------------------ the schedule
    def mass_factor_at(self, t: np.ndarray) -> np.ndarray:
        """(N,) the object's mass over its start mass at times ``t`` (s): the ramp of the ``mass`` family."""
        frac = np.minimum(1.0, np.maximum(0.0, (t - self.mass_start) / np.maximum(self.mass_ramp, 1e-9)))
        return np.where(t <= self.mass_start, 1.0, 1.0 + frac * (self.mass_scale - 1.0))

    def force_at(self, t: np.ndarray) -> np.ndarray:
        """(N, 3) the sum of the force pulses (world, N) active at times ``t``."""
        active = (self.pulse_t0 <= t[:, None]) & (t[:, None] < self.pulse_t1)
        return np.where(active[:, :, None], self.pulse_f, 0.0).sum(axis=1)

    def schedule(self, t: np.ndarray) -> Schedule:
        """What the disturbances set before the step from times ``t`` (s); the new mass factors are kept."""
        factor = self.mass_factor_at(t)
        changed = factor != self.mass_factor
        self.mass_factor = np.where(changed, factor, self.mass_factor)
        gravity = None
        if self.spec.gravity_varies:
            g = self._gravity0
            if self.spec.turn:  # the hand turned by R (tilt, then turn): in its frame gravity turns by R^T
                turns = zip(self.drawn, t.tolist(), strict=True)
                g = np.array([g if dr is None else dr.rotation(ti).T @ g for dr, ti in turns])
            om = 2 * np.pi * self.carry_freq
            gravity = g + self.carry_amp * om**2 * np.sin(om * t[:, None] + self.carry_phase)  # g - a(t)
        has = self.n_pulses > 0
        force = self.force_at(t) if has.any() else None
        return Schedule(changed, self.mass_scale0 * self.mass_factor, gravity, force, has)

    # ------------------------------------------------------------------ per step
    def after_physics(self, displacement: np.ndarray, grip: np.ndarray, dropped: np.ndarray) -> np.ndarray:
        """After the physics: the displacement (m) and grip force (N) of each simulation; returns the dropped flags."""
        s, L = self.spec, self.spec.error_len
        self.displacement = displacement
        self.max_displacement = np.maximum(self.max_displacement, displacement)
        dropped = dropped | (displacement > s.drop_distance_m)
        self.grip = grip
        slot = self.errors_written % L
        full = self.errors_written >= L
        oldest = self.errors[self._rows, slot]
        err = np.abs(grip - s.grip_target_n)
        self.error_sum = np.where(full, self.error_sum - oldest, self.error_sum) + err
        self.errors[self._rows, slot] = err
        self.errors_written = self.errors_written + 1
        return dropped

    def success(self, dropped: np.ndarray) -> np.ndarray:
        """(N,) never dropped, never displaced beyond ``slip_tolerance_m``, mean grip error in tolerance."""
        s = self.spec
        count = np.minimum(self.errors_written, s.error_len)
        ok = ~dropped & ~(self.max_displacement > s.slip_tolerance_m) & (count > 0)
        return ok & (self.error_sum / np.maximum(count, 1) <= s.grip_tolerance_n)

    def reward_terms(self, action: np.ndarray, dropped: np.ndarray) -> dict[str, np.ndarray]:
        """The reward terms (N,) each (HoldForceEnv's docstring); remembers ``action`` for the next action rate."""
        s, w = self.spec, self.spec.reward_weights
        terms = {
            "grip": -w["grip"] * np.abs(self.grip - s.grip_target_n) / s.grip_target_n,
            "slip": -w["slip"] * self.displacement / s.slip_tolerance_m,
            "drop": np.where(dropped, -w["drop"], 0.0),
            "alive": np.where(dropped, 0.0, w["alive"]),
            "action_rate": -w["action_rate"] * row_dots(action - self.prev_action) / s.n_actions,
        }
        self.prev_action = np.array(action, dtype=np.float64)
        return terms

    def info(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The task's info keys, (N, ...) each: ``grip_target``, ``grip_error``, ``mass_factor``,
        ``external_force``, ``carry_offset``, ``turn_angle``, ``max_displacement``."""
        om = 2 * np.pi * self.carry_freq
        has = (self.n_pulses > 0)[:, None]
        turn = np.zeros(self.n)
        if self.spec.turn:
            turns = zip(self.drawn, t.tolist(), strict=True)
            turn = np.array([0.0 if dr is None else dr.turn_angle_at(ti) for dr, ti in turns])
        return {
            "grip_target": np.full(self.n, self.spec.grip_target_n),
            "grip_error": self.grip - self.spec.grip_target_n,
            "mass_factor": self.mass_factor.copy(),
            "external_force": np.where(has, self.force_at(t), 0.0),
            "carry_offset": self.carry_amp * (np.sin(om * t[:, None] + self.carry_phase) - np.sin(self.carry_phase)),
            "turn_angle": turn,
            "max_displacement": self.max_displacement.copy(),
        }
