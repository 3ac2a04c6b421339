"""Batched simulation: native Gymnasium vector environments on ``mujoco.batch``.

    import gymnasium as gym
    import dexgym

    envs = gym.make_vec("dexgym/Grasp-v0", num_envs=64, vectorization_mode="vector_entry_point", nthread=2)
    obs, info = envs.reset(seed=0)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())

``gym.make_vec`` with ``vectorization_mode="vector_entry_point"`` (the default for these ids) builds
a :class:`~dexgym.vector.env.DexHandVectorEnv`: all N simulations step through one
``mujoco.batch.Batch`` on ``nthread`` threads, and observations, tactile readings, rewards and
resets are computed vectorised in numpy -- bit-identical to N single environments for the same
seeds and actions. Autoreset: ``NEXT_STEP`` by default (Gymnasium's, as ``SyncVectorEnv``),
``SAME_STEP`` or ``DISABLED`` via ``autoreset_mode=`` (see :mod:`dexgym.vector.env`).

Every id has one. ``dexgym/Grasp-v0``, ``dexgym/HoldForce-v0``, ``dexgym/ReachGrasp-v0`` and the in-hand ids
(``Translate``, ``Rotate``, ``TranslateRotate``) -- the :class:`~dexgym.envs.base.DexHandEnv` family, every hand,
object, observation and control mode -- have their tasks in numpy over the N simulations: the single env's own
task definitions on arrays (``dexgym.envs.*_task``) driven by :mod:`dexgym.vector.tasks` and
:mod:`dexgym.vector.reach_grasp`; the two-finger ids (``TactileRotate``, ``TactileRegrasp``) run N single envs'
own task code with their physics in one persistent batch
(:class:`~dexgym.vector.batched_physics.BatchedPhysicsVectorEnv`): the same results by construction, the physics
on several threads, the task code serial.

Also here: :mod:`dexgym.vector.sb3` (an SB3 ``VecEnv`` adapter, used by ``train.py``),
:mod:`dexgym.vector.experts` (N experts acting on batched observations) and
:mod:`dexgym.vector.record` (N episodes recorded at once into a LeRobot dataset).
"""

from dexgym.envs import VECTOR_ENTRY_POINTS
from dexgym.vector.batched_physics import BatchedPhysicsVectorEnv
from dexgym.vector.env import DexHandVectorEnv, parse_autoreset_mode
from dexgym.vector.tasks import GraspVectorEnv, HoldForceVectorEnv

__all__ = [
    "VECTOR_ENTRY_POINTS",
    "BatchedPhysicsVectorEnv",
    "DexHandVectorEnv",
    "GraspVectorEnv",
    "HoldForceVectorEnv",
    "parse_autoreset_mode",
]
