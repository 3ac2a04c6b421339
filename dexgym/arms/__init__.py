"""Robot arms as data (:class:`ArmModel`), the shipped PA10-7C, the builder and the kinematics.

An arm is a serial chain of modified DH rows (a :class:`~dexgym.hands.model.FingerSpec`) that the
hands' own builder turns into MuJoCo bodies, with a :class:`~dexgym.hands.model.HandModel` mounted
on its flange; :class:`ArmHandKinematics` evaluates the same rows in numpy and CasADi.
"""

from dexgym.arms.builder import ARM_CONTROL_MODES, ArmNames, add_arm_hand, build_arm_hand_spec
from dexgym.arms.kinematics import ArmHandKinematics
from dexgym.arms.library import ARMS, make_arm, pa10
from dexgym.arms.model import ArmModel

__all__ = [
    "ARMS",
    "ARM_CONTROL_MODES",
    "ArmHandKinematics",
    "ArmModel",
    "ArmNames",
    "add_arm_hand",
    "build_arm_hand_spec",
    "make_arm",
    "pa10",
]
