"""Hands as data (:class:`HandModel`), the shipped hands and the MjSpec builder."""

from dexgym.hands.builder import CONTROL_MODES, HandNames, add_chain, add_hand, build_hand_spec
from dexgym.hands.library import HANDS, make_hand
from dexgym.hands.model import (
    ActuatorSpec,
    BoxGeom,
    DHRow,
    FingerSpec,
    GeomSpec,
    HandModel,
    InHandStart,
    JointSpec,
    MeshSpec,
    PadSpec,
    SprungTip,
)

__all__ = [
    "CONTROL_MODES",
    "HANDS",
    "ActuatorSpec",
    "BoxGeom",
    "DHRow",
    "FingerSpec",
    "GeomSpec",
    "HandModel",
    "InHandStart",
    "HandNames",
    "JointSpec",
    "MeshSpec",
    "PadSpec",
    "SprungTip",
    "add_chain",
    "add_hand",
    "build_hand_spec",
    "make_hand",
]
