"""dexgym: Gymnasium environments of MuJoCo robot hands with tactile fingertips.

Importing the package registers the environments (``gym.make("dexgym/Grasp-v0")``); it never
imports torch or the learning stack.
"""

from dexgym.envs import ENV_SPECS, register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_SPECS", "__version__", "register_envs"]
