"""What every dexgym env does at the end of a step: its own time limit and MuJoCo's divergence check.

* **Time limit.** An episode lasts ``episode_seconds`` of simulated time, ``episode_seconds / dt`` control
  steps, whatever ``frame_skip`` is; the env truncates it itself (the ids are registered without a step
  count, see :mod:`dexgym.envs`). :class:`EpisodeSpec` makes ``env.spec.max_episode_steps`` report it.
* **Divergence.** MuJoCo checks every substep for NaN, inf or huge values (> 1e10) in qpos, qvel and
  qacc; on one it raises a warning (``mjWARN_BADQPOS``, ``mjWARN_BADQVEL``, ``mjWARN_BADQACC``), resets
  the whole state to the model's defaults and goes on. The state after such a step is finite but not
  the task's. :func:`physics_divergence` reads (and clears) those warnings; the envs then end the
  episode with ``truncated=True``, ``info["physics_diverged"]=True`` and the warnings' names in
  ``info["physics_warning"]`` (``""`` otherwise; both keys are in every ``info``, the reset's too).
"""

from __future__ import annotations

import dataclasses

import mujoco
from gymnasium.envs.registration import EnvSpec

#: MuJoCo's warnings that mean the simulation diverged (and MuJoCo reset its state)
DIVERGENCE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)
#: warning index -> its name in MuJoCo (``mjWARN_BADQACC``, ...)
MUJOCO_WARNING_NAMES = {int(w): n for n, w in mujoco.mjtWarning.__members__.items() if n.startswith("mjWARN_")}
_QPOS, _QVEL, _QACC = DIVERGENCE_WARNINGS


def physics_divergence(data: mujoco.MjData) -> str:
    """The names of the divergence warnings ``data`` raised since the last call, comma-separated ('' if none).

    The counters read are cleared, so the next call reports only new ones. ~1.5 us when there are none.
    """
    counts = data.warning.number
    if not (counts[_QPOS] or counts[_QVEL] or counts[_QACC]):
        return ""
    names = ",".join(MUJOCO_WARNING_NAMES[i] for i in DIVERGENCE_WARNINGS if counts[i])
    for i in DIVERGENCE_WARNINGS:
        counts[i] = 0
    return names


class EpisodeSpec:
    """Mixin for a ``gym.Env`` that truncates its own episodes after ``self._episode_steps`` steps.

    ``gym.make`` sets the unwrapped env's ``spec`` with ``max_episode_steps=None`` (nothing is registered);
    reading it back gives the env's own count, so ``env.spec.max_episode_steps`` follows ``frame_skip``.
    """

    _spec: EnvSpec | None = None
    _episode_steps: int = 1

    @property
    def spec(self) -> EnvSpec | None:
        spec = self._spec
        if spec is not None and spec.max_episode_steps is None:
            spec = dataclasses.replace(spec, max_episode_steps=self._episode_steps)
        return spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        self._spec = value


__all__ = ["DIVERGENCE_WARNINGS", "MUJOCO_WARNING_NAMES", "EpisodeSpec", "physics_divergence"]
