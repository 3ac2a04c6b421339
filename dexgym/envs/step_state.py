"""What a :class:`~dexgym.envs.base.DexHandEnv` hands a batched driver: its step pipeline's constants and, after a
reset, its per-episode bookkeeping (besides the simulation state and the task's own arrays).

The native vector env (:mod:`dexgym.vector.env`) resets a scalar worker env and copies what it reads here into
its row: :meth:`DexHandEnv.pipeline_layout` once, :meth:`DexHandEnv.step_state` after every reset.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dexgym.envs.action_map import ActionMap
from dexgym.tactile import TactileFrame


class PipelineLayout(NamedTuple):
    """The constants of an env's step pipeline."""

    action_map: ActionMap  #: action -> actuator controls
    joint_qpos: slice | np.ndarray  #: the hand's joints in ``qpos`` / ``qvel``
    joint_dof: slice | np.ndarray
    obs_keys: tuple[str, ...]  #: the observation's keys in its order
    observe_state: bool  #: the observation has the object's pose and velocity
    observe_tactile: bool  #: the observation has the pads' readings


class StepState(NamedTuple):
    """An env's bookkeeping carried from step to step (copies)."""

    step_count: int  #: control steps in this episode
    clipped_total: int  #: action components clipped to [-1, 1] in this episode
    dropped: bool
    ref_object_pos: np.ndarray  #: (3,) where the object started (world, m)
    fn_tip: np.ndarray  #: (n_fingers,) fingertip normal forces (N)
    force_table: np.ndarray  #: (4, n_fingers) normal, tangential, link forces (N) and slip speeds (m/s)
    tactile_frame: TactileFrame  #: the pads' last reading
    tangential: np.ndarray  #: (n_fingers, 3) the pads' tangential forces (fingertip frames, N)
