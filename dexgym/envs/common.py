"""What every dexgym env shares, whichever family (the five-finger :class:`~dexgym.envs.base.DexHandEnv` and its
subclasses, the two-finger :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv`): the ``info`` keys every env
returns (:data:`COMMON_INFO_KEYS`, one meaning each) and the acting policy's report in them, the control period and
episode length, the clock, the observation's packing, rendering, closing and pickling.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

#: The expert keys of every ``info`` (reset and step), when no expert reported: solve time (s), status.
EXPERT_INFO_DEFAULTS: dict[str, Any] = {"expert_solve_time_s": 0.0, "expert_status": "none"}


def expert_info(diagnostics: Mapping[str, Any]) -> dict[str, Any]:
    """The ``info`` keys of an expert's diagnostics: ``expert_solve_time_s`` and ``expert_status`` only.

    Experts report other diagnostics only on some steps; keeping them out of ``info`` keeps its keys fixed.
    """
    out = dict(EXPERT_INFO_DEFAULTS)
    if "solve_time_s" in diagnostics:
        out["expert_solve_time_s"] = float(diagnostics["solve_time_s"])
    if "status" in diagnostics:
        out["expert_status"] = str(diagnostics["status"])
    return out


class PolicyReports:
    """Mixin of every dexgym env (both families): the acting policy's report for the next step's ``info``.

    An expert calls ``env.unwrapped.set_policy_diagnostics(diag)`` with its diagnostics; the step that applies
    its action puts ``solve_time_s`` and ``status`` into ``info["expert_solve_time_s"]`` and
    ``info["expert_status"]`` (:func:`expert_info`), then forgets them; the rest stays in ``expert.diagnostics``.
    """

    _policy_diagnostics: dict[str, Any] = {}  # noqa: RUF012 - replaced per instance, never mutated

    def set_policy_diagnostics(self, diagnostics: dict[str, Any]) -> None:
        """Let the acting policy (an expert) report its solve time and status for the next ``info``."""
        self._policy_diagnostics = diagnostics

    def _policy_info(self) -> dict[str, Any]:
        """The expert keys of this step's ``info`` (the defaults when nothing was reported); clears the report."""
        diagnostics, self._policy_diagnostics = self._policy_diagnostics, {}
        return expert_info(diagnostics) if diagnostics else dict(EXPERT_INFO_DEFAULTS)


def pack_observation(obs: dict[str, np.ndarray], keys: list[str], flat: bool) -> dict[str, np.ndarray] | np.ndarray:
    """``obs`` in the observation space's key order ``keys``: a ``Dict`` value, or with ``flat`` one vector of
    the keys' values concatenated in that order (what ``flat_obs=True`` returns; the native vector env agrees)."""
    if flat:
        return np.concatenate([obs[k].ravel() for k in keys])
    return {k: obs[k] for k in keys}


#: The ``info`` keys every dexgym env returns, whichever family, each with one meaning (per-fingertip arrays have one
#: entry per fingertip: the five-finger hands' fingertips, the two-finger hand's pads). Each env adds its task's keys
#: and ``reward_<term>`` per reward term (the reward is exactly their sum); the keys of reset's ``info`` are those of
#: every step (reward terms 0.0 there), so they never change within an episode.
COMMON_INFO_KEYS: dict[str, str] = {
    "is_success": "the task's success criterion holds now (False on a step whose physics diverged)",
    "contact_normal_force": "(n_tips,) N: the solver's normal force at each fingertip / pad",
    "contact_tangential_force": "(n_tips,) N: the magnitude of the solver's tangential force there",
    "link_contact_force": "(n_tips,) N: the normal force on the finger's other links",
    "slip_speed": "(n_tips,) m/s: the object's tangential speed over a touching fingertip / pad (0 without touch)",
    "slip": "(n_tips,) bool: slip_speed above the env's slip_speed_threshold",
    "grip_force": "N: half the summed normal forces of the touching fingertips / pads (seed 004's (F_1 + F_2) / 2)",
    "object_displacement": "m: the object's distance from where the episode's hold began",
    "dropped": "bool: the task's drop condition has held (the episode terminates)",
    "action_clipped": "action components outside [-1, 1] this step (clipped)",
    "action_clipped_total": "the same, summed over the episode",
    "physics_diverged": "bool: MuJoCo reset a diverged state this step (the episode is truncated)",
    "physics_warning": "MuJoCo's warning names of that divergence ('' when none)",
    "expert_solve_time_s": "s: the acting expert's solve time for this step's action (0.0 when none reported)",
    "expert_status": "the acting expert's status ('none' when none reported)",
}


def common_info(
    *,
    success: bool,
    normal_n: np.ndarray,
    tangential_n: np.ndarray,
    link_n: np.ndarray,
    slip_speed: np.ndarray,
    slip_threshold: float,
    grip_n: float,
    displacement_m: float,
    dropped: bool,
    clipped: int,
    clipped_total: int,
    physics_warning: str,
) -> dict[str, Any]:
    """The :data:`COMMON_INFO_KEYS` of a step (the expert keys at their defaults: the step's report replaces them)."""
    diverged = bool(physics_warning)
    slip_speed = np.asarray(slip_speed, dtype=float)
    return {
        "is_success": bool(success) and not diverged,
        "contact_normal_force": np.asarray(normal_n, dtype=float),
        "contact_tangential_force": np.asarray(tangential_n, dtype=float),
        "link_contact_force": np.asarray(link_n, dtype=float),
        "slip_speed": slip_speed,
        "slip": slip_speed > slip_threshold,
        "grip_force": float(grip_n),
        "object_displacement": float(displacement_m),
        "dropped": bool(dropped),
        "action_clipped": int(clipped),
        "action_clipped_total": int(clipped_total),
        "physics_diverged": diverged,
        "physics_warning": physics_warning,
        **EXPERT_INFO_DEFAULTS,
    }


class EnvCommon:
    """Mixin of every dexgym env: ``dt``, ``max_episode_steps``, the clock, rendering, ``close`` and pickling.

    An env using it has ``model``, ``data``, ``frame_skip``, ``_episode_steps``, ``render_mode``, ``width``,
    ``height`` and ``_renderer`` (an offscreen renderer or None).
    """

    # ------------------------------------------------------------------ construction (the same in both families)
    def _init_episode(self, episode_seconds: float | None, tactile: Any, n_taxels: int) -> None:
        """``episode_seconds`` (an override of the class's, or None) and the episode's length in steps, checked
        against the tactile latency (:func:`dexgym.envs.validation.check_episode`)."""
        from dexgym.envs.validation import check_episode

        if episode_seconds is not None:
            self.episode_seconds = episode_seconds
        self._episode_steps = check_episode(type(self).__name__, self.episode_seconds, self.dt, tactile, n_taxels)

    def _init_rendering(self, render_mode: str | None, width: int, height: int) -> None:
        """Render settings; MuJoCo's offscreen buffer is enlarged to hold the requested image (default 640 x 480)."""
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        vis = self.model.vis.global_
        vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
        self._renderer = None

    def _init_observation_space(self, dict_space: Any) -> None:
        """The observation space: the Dict ``dict_space``, flattened with ``flat_obs`` (its keys' order kept)."""
        from gymnasium import spaces

        self.dict_observation_space = dict_space
        self.observation_space = spaces.flatten_space(dict_space) if self.flat_obs else dict_space
        self._obs_keys = list(dict_space.keys())

    def _reward_weights(self, overrides: Mapping[str, float] | None) -> dict[str, float]:
        """The class's default reward weights with ``overrides`` (names checked by the argument schema)."""
        return {**self.default_reward_weights, **(overrides or {})}

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.model.opt.timestep * self.frame_skip

    @property
    def max_episode_steps(self) -> int:
        """Episode length in control steps: ``episode_seconds / dt`` (it follows ``frame_skip``).

        The env truncates its episodes itself after this many steps (``env.spec.max_episode_steps``
        reports it; see :mod:`dexgym.envs.episode`).
        """
        return self._episode_steps

    @property
    def time_s(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    def _now(self) -> np.ndarray:
        """The simulation time as a (1,) array: what a task written on arrays (N = 1) is given (s)."""
        return np.array([self.data.time])

    #: the camera :meth:`render` shows
    render_camera: str = "overview"

    def _render_heatmap(self) -> np.ndarray:  # pragma: no cover - each family's pads
        """RGB heat map of the pads' current reading, ``width`` wide."""
        raise NotImplementedError

    def render(self) -> np.ndarray | None:
        """RGB image of the ``render_camera`` view with the pads' heat maps beneath (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        from dexgym.rendering import offscreen_renderer

        if self._renderer is None:
            self._renderer = offscreen_renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera=self.render_camera)
        return np.concatenate([self._renderer.render(), self._render_heatmap()], axis=0)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_renderer"] = None  # rebuilt on demand (a GL context does not pickle)
        return state
