"""What every dexgym env shares, whichever family (the five-finger :class:`~dexgym.envs.base.DexHandEnv` and its
subclasses, the two-finger :class:`~dexgym.envs.tactile_two_finger.TactileTwoFingerEnv`): the control period and
episode length, the clock, the acting policy's report in ``info``, the observation packing, closing and pickling.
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


class EnvCommon:
    """Mixin of every dexgym env: ``dt``, ``max_episode_steps``, the clock, rendering, ``close`` and pickling.

    An env using it has ``model``, ``data``, ``frame_skip``, ``_episode_steps``, ``render_mode``, ``width``,
    ``height`` and ``_renderer`` (an offscreen renderer or None).
    """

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
