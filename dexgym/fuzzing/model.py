"""The fuzz's model of the documented API: the ids, and per id each argument's valid draws and its named invalid
values (:data:`ARGUMENTS`), and the combinations of valid values an id refuses (:data:`COMBINATIONS`).

It is written from the documentation (README, the envs' docstrings), not from the envs' validation code: it is
the oracle the constructor cases (:mod:`dexgym.fuzzing.runner`) are judged by.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

FIVE_FINGER = ("dexgym/Grasp-v0", "dexgym/HoldForce-v0")
IN_HAND = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")
TWO_FINGER = ("dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0")
REACH = ("dexgym/ReachGrasp-v0",)
#: the 8 ids
ENV_IDS = FIVE_FINGER + IN_HAND + TWO_FINGER + REACH

NAN, INF = float("nan"), float("inf")


# ---------------------------------------------------------------------- the documented arguments
Draw = Callable[[np.random.Generator], Any]


@dataclass(frozen=True)
class Arg:
    """One documented keyword argument: how to draw a valid value, and invalid ones with their reason.

    ``valid=None``: an argument the id documents as refused whatever its value (ReachGrasp's
    ``object_pos_noise_m``): a case that draws it always passes one of its ``invalid`` values.
    """

    valid: Draw | None
    invalid: tuple[tuple[Any, str], ...]
    #: the nested key the message must name too, per invalid value (None: only the argument)
    nested: tuple[str | None, ...] = ()

    def draw_invalid(self, rng: np.random.Generator) -> tuple[Any, str, str | None]:
        k = int(rng.integers(len(self.invalid)))
        value, why = self.invalid[k]
        return copy.deepcopy(value), why, (self.nested[k] if self.nested else None)


def _uniform(lo: float, hi: float) -> Draw:
    return lambda rng: float(rng.uniform(lo, hi))


def _integer(lo: int, hi: int) -> Draw:
    return lambda rng: int(rng.integers(lo, hi + 1))


def _pick(*values: Any) -> Draw:
    return lambda rng: copy.deepcopy(values[int(rng.integers(len(values)))])


def _bad_number(low_bad: Any = -1.0, high_bad: Any = None) -> tuple[tuple[Any, str], ...]:
    """The standard invalid values of a finite physical number (plus the range's own)."""
    out = [(NAN, "nan"), (INF, "inf"), (-INF, "inf"), ("0.3", "type"), (None, "type"), (True, "type"), ([1.0], "type")]
    if low_bad is not None:
        out.append((low_bad, "range"))
    if high_bad is not None:
        out.append((high_bad, "range"))
    return tuple(out)


_BOOL = Arg(_pick(True, False), (("false", "type"), (1, "type"), (None, "type"), (0.0, "type")))


def _tactile(max_threshold_n: float) -> Arg:
    def valid(rng: np.random.Generator) -> dict[str, Any]:
        options = {
            "noise_std_n": float(rng.uniform(0.0, 0.3)),
            "bits": int(rng.integers(0, 17)),
            "full_scale_n": float(rng.uniform(1.0, 20.0)),
            "dead_fraction": float(rng.uniform(0.0, 0.5)),
            "latency_steps": int(rng.integers(0, 4)),
            "contact_threshold_n": float(rng.uniform(0.0, min(1.0, max_threshold_n))),
            "tangential": [None, True, False][int(rng.integers(3))],
        }
        keys = list(options)
        chosen = rng.choice(len(keys), size=int(rng.integers(1, 4)), replace=False)
        return {keys[i]: options[keys[i]] for i in chosen}

    bad = [
        ({"noise_std_n": -0.1}, "negative", "noise_std_n"),
        ({"noise_std_n": NAN}, "nan", "noise_std_n"),
        ({"noise_std_n": INF}, "inf", "noise_std_n"),
        ({"noise_std_n": "0.02"}, "type", "noise_std_n"),
        ({"noise_std_n": None}, "type", "noise_std_n"),
        ({"bits": -1}, "range", "bits"),
        ({"bits": 40}, "range", "bits"),
        ({"bits": 2.5}, "type", "bits"),
        ({"bits": True}, "type", "bits"),
        ({"full_scale_n": 0.0}, "range", "full_scale_n"),
        ({"full_scale_n": INF}, "inf", "full_scale_n"),
        ({"full_scale_n": NAN}, "nan", "full_scale_n"),
        ({"dead_fraction": 1.0}, "range", "dead_fraction"),
        ({"dead_fraction": -0.1}, "negative", "dead_fraction"),
        ({"latency_steps": -1}, "negative", "latency_steps"),
        ({"latency_steps": 10**9}, "range", "latency_steps"),
        ({"latency_steps": 1.5}, "type", "latency_steps"),
        ({"contact_threshold_n": -0.1}, "negative", "contact_threshold_n"),
        ({"contact_threshold_n": INF}, "inf", "contact_threshold_n"),
        ({"contact_threshold_n": 1e9}, "range", "contact_threshold_n"),
        ({"tangential": "yes"}, "type", "tangential"),
        ({"bogus": 1.0}, "unknown key", "bogus"),
        (5, "type", None),
        ("noise", "type", None),
    ]
    return Arg(valid, tuple((v, w) for v, w, _ in bad), tuple(n for _, _, n in bad))


def _reward_weights(terms: tuple[str, ...]) -> Arg:
    def valid(rng: np.random.Generator) -> dict[str, float]:
        chosen = rng.choice(len(terms), size=int(rng.integers(1, len(terms) + 1)), replace=False)
        return {terms[i]: float(rng.uniform(0.0, 5.0)) for i in chosen}

    t = terms[0]
    bad = [
        ({"bogus": 1.0}, "unknown key", "bogus"),
        ({t: NAN}, "nan", t),
        ({t: INF}, "inf", t),
        ({t: -1.0}, "negative", t),
        ({t: "1"}, "type", t),
        (5, "type", None),
    ]
    return Arg(valid, tuple((v, w) for v, w, _ in bad), tuple(n for _, _, n in bad))


def _vector(n: int, hi: float, too_big: float) -> Arg:
    return Arg(
        lambda rng: tuple(float(x) for x in rng.uniform(0.0, hi, n)),
        (
            ((too_big,) * n, "range"),
            ((-0.001,) * n, "negative"),
            ((NAN,) * n, "nan"),
            ((INF,) * n, "inf"),
            (0.001, "type"),
            ((0.0,) * (n - 1), "shape"),
            ("x" * n, "type"),
            (None, "type"),
        ),
    )


def _pair(lo: float, hi: float, too_big: float) -> Arg:
    def valid(rng: np.random.Generator) -> tuple[float, float]:
        a, b = sorted(rng.uniform(lo, hi, 2))
        return (float(a), float(b))

    return Arg(
        valid,
        (
            ((hi, lo), "order"),
            ((lo, INF), "inf"),
            ((NAN, hi), "nan"),
            ((-1.0, hi), "negative"),
            ((lo, too_big), "range"),
            (hi, "type"),
            ((lo, hi, hi), "shape"),
            ("ab", "type"),
        ),
    )


def _common(max_threshold_n: float, terms: tuple[str, ...]) -> dict[str, Arg]:
    """The arguments every env takes (with the ranges the README and docstrings give)."""
    return {
        "obs_mode": Arg(
            _pick("state", "tactile", "state+tactile"), (("pixels", "choice"), (None, "type"), (1, "type"))
        ),
        "control": Arg(_pick("position", "torque"), (("velocity", "choice"), (None, "type"), (True, "type"))),
        "tactile": _tactile(max_threshold_n),
        "frame_skip": Arg(
            _integer(5, 40),
            ((0, "range"), (-3, "negative"), (1000, "range"), (2.5, "type"), (True, "type"), ("20", "type")),
        ),
        "flat_obs": _BOOL,
        "object_yaw_noise_rad": Arg(_uniform(0.0, 0.5), _bad_number(-0.1, 10.0)),
        "slip_speed_threshold": Arg(_uniform(0.001, 0.1), _bad_number(-0.01)),
        "reward_weights": _reward_weights(terms),
        # ("human" and "rgb_array_list" are Gymnasium's: gym.make wraps them around "rgb_array")
        "render_mode": Arg(_pick(None, "rgb_array"), (("depth", "choice"), (5, "type"))),
        "width": Arg(
            _integer(16, 640), ((0, "range"), (-5, "negative"), (2.5, "type"), (10**6, "range"), (True, "type"))
        ),
        "height": Arg(_integer(16, 480), ((0, "range"), (-5, "negative"), ("360", "type"))),
        "episode_seconds": Arg(
            _pick(None, 1.0, 2.5, 5.0),
            tuple(x for x in _bad_number(0.0, 1e9) if x[0] is not None) + ((0.001, "range"),),
        ),
    }


_GRASP_TERMS = ("reach", "contact", "hold", "drop", "action_rate")
_HOLD_TERMS = ("grip", "slip", "drop", "alive", "action_rate")
_IN_HAND_TERMS = ("position", "rotation", "success", "slip", "drop", "action_rate")
_ROTATE_TERMS = ("orientation", "success", "grip", "slip", "drop", "action_rate")
_REGRASP_TERMS = ("index", "success", "grip", "slip", "drop", "action_rate")
_REACH_TERMS = ("reach", "contact", "lift", "hold", "success", "drop", "action_rate")


_BAD_HANDS = (("shadow", "choice"), (5, "type"), (None, "type"), (["dlr_hit2"], "type"))
_BAD_OBJECTS = (("teapot", "choice"), (3, "type"), (None, "type"))


def _physics() -> dict[str, Arg]:
    """The object's physics and the solver options every DexHandEnv id takes (the arm's too)."""
    return {
        "friction": Arg(_uniform(0.1, 1.5), _bad_number(-0.1, 100.0)),
        "mass_noise": Arg(_uniform(0.0, 0.5), _bad_number(-0.1, 1.0)),
        "quality_info": _BOOL,
        "noslip": Arg(_pick(None, True, False), ((5, "type"), ("on", "type"))),
    }


def _five_finger(terms: tuple[str, ...], in_hand: bool) -> dict[str, Arg]:
    hands = ("dlr_hit2", "four_finger", "dlr_hit2_synergy") + (() if in_hand else ("tendon3",))
    objects = ("cylinder", "bottle", "sphere") + (() if in_hand else ("box",))
    bad_hands = list(_BAD_HANDS)
    bad_objects = list(_BAD_OBJECTS)
    if in_hand:  # combinations the in-hand tasks cannot run (the NLP start needs motors and a smooth object)
        bad_hands.append(("tendon3", "combination"))
        bad_objects.append(("box", "combination"))
    physics = _physics()
    out = {
        **_common(16 * 1.0, terms),
        "hand": Arg(_pick(*hands), tuple(bad_hands)),
        "object": Arg(_pick(*objects), tuple(bad_objects)),
        "friction": physics.pop("friction"),
        "object_pos_noise_m": _vector(3, 0.006, 0.5),
        **physics,
    }
    if not in_hand:  # Grasp and HoldForce: the start (README: `closing` or seed 003's `robust`, not for tendon3)
        out["grasp"] = Arg(
            _pick("closing", "robust"), (("stable", "choice"), (None, "type"), (5, "type"), (["robust"], "type"))
        )
    return out


def _refused(*values: Any) -> Arg:
    """An argument the id documents as refused whatever its value (no valid value)."""
    return Arg(None, tuple((v, "combination") for v in values))


def _region() -> Arg:
    """ReachGrasp's ``workspace``: (x_lo, x_hi, y_lo, y_hi) m, lo <= hi, inside the outer region."""
    x0, x1, y0, y1 = 0.42, 0.78, -0.24, 0.24  # dexgym.arms.workspace.OUTER_REGION, as documented

    def valid(rng: np.random.Generator) -> tuple[float, float, float, float]:
        xs, ys = sorted(rng.uniform(x0, x1, 2)), sorted(rng.uniform(y0, y1, 2))
        return (float(xs[0]), float(xs[1]), float(ys[0]), float(ys[1]))

    return Arg(
        valid,
        (
            ((0.3, 0.9, -0.1, 0.1), "range"),
            ((0.5, 0.7, -0.1, 0.5), "range"),
            ((0.7, 0.5, -0.1, 0.1), "order"),
            ((0.5, 0.7, NAN, 0.1), "nan"),
            ((0.5, INF, -0.1, 0.1), "inf"),
            ((0.5, 0.7, -0.1), "shape"),
            (0.6, "type"),
            ("abcd", "type"),
            (None, "type"),
            ((True, 0.7, -0.1, 0.1), "type"),
        ),
    )


def _reach(terms: tuple[str, ...]) -> dict[str, Arg]:
    """ReachGrasp-v0 (its docstring, README): the arm's own kwargs, the base's, and the two it refuses."""
    return {
        **_common(16 * 1.0, terms),
        "hand": Arg(
            _pick("dlr_hit2", "four_finger"),
            (*_BAD_HANDS, ("tendon3", "combination"), ("dlr_hit2_synergy", "combination")),
        ),
        "object": Arg(_pick("cylinder", "bottle", "sphere", "box"), _BAD_OBJECTS),
        "control": Arg(
            _pick("position", "velocity", "torque"), (("impedance", "choice"), (None, "type"), (True, "type"))
        ),
        **_physics(),
        "arm": Arg(_pick("pa10"), (("ur5", "choice"), (5, "type"), (None, "type"), (["pa10"], "type"))),
        "workspace": _region(),
        "object_yaw_range_rad": Arg(_uniform(0.0, math.pi), _bad_number(-0.1, 10.0)),
        "object_pose_noise": Arg(
            lambda rng: (float(rng.uniform(0.0, 0.01)), float(rng.uniform(0.0, 0.1))),
            (
                ((NAN, 0.02), "nan"),
                ((0.002, INF), "inf"),
                ((-0.001, 0.02), "negative"),
                ((0.01,), "shape"),
                ((0.0, 0.0, 0.0), "shape"),
                (0.002, "type"),
                ("ab", "type"),
                (None, "type"),
            ),
        ),
        "start_noise_rad": Arg(_pick(None, 0.0, 0.02, 0.1), tuple(x for x in _bad_number(-0.1) if x[0] is not None)),
        # the fixed-hand placement noise: refused here ("does not apply to ReachGrasp-v0"), whatever the value
        "object_pos_noise_m": _refused((0.004, 0.004, 0.0), (0.0, 0.0, 0.0), NAN),
        "object_yaw_noise_rad": _refused(0.26, 0.0, -1.0),
    }


def _disturbances() -> Arg:
    def valid(rng: np.random.Generator) -> Any:
        families = ["mass", "wrench", "carry", "turn"]
        chosen = [families[i] for i in sorted(rng.choice(4, size=int(rng.integers(0, 4)), replace=False))]
        if rng.random() < 0.5:
            return chosen
        overrides = {
            "mass": {"scale": (1.0, float(rng.uniform(1.0, 1.5))), "start_s": float(rng.uniform(0.0, 2.0))},
            "wrench": {"count": (0, int(rng.integers(0, 4))), "force_n": float(rng.uniform(0.0, 1.0))},
            "carry": {"amplitude_m": float(rng.uniform(0.0, 0.03)), "frequency_hz": (0.2, 0.5)},
            "turn": {"axis_palm": tuple(float(x) for x in rng.normal(size=3)), "angles_deg": (0.0, 20.0)},
        }
        return {f: overrides[f] for f in chosen}

    bad = [
        ({"turn": {"axis_palm": (0.0, 0.0, 0.0)}}, "degenerate", "axis_palm"),
        ({"carry": {"amplitude_m": NAN}}, "nan", "amplitude_m"),
        ({"mass": {"scale": -5.0}}, "negative", "scale"),
        ({"mass": {"scale": (1.4, 1.1)}}, "order", "scale"),
        ({"wrench": {"count": -1}}, "negative", "count"),
        ({"wrench": {"force_n": INF}}, "inf", "force_n"),
        ({"wrench": {"duration_s": 0.0}}, "range", "duration_s"),
        ({"carry": {"frequency_hz": -1.0}}, "negative", "frequency_hz"),
        ({"carry": {"amplitud": 1}}, "unknown key", "amplitud"),
        ({"turn": {"angles_deg": []}}, "range", "angles_deg"),
        ({"turn": {"dwell_s": NAN}}, "nan", "dwell_s"),
        (("quake",), "choice", "quake"),
        ({"mass": 5}, "type", "mass"),
        (5, "type", None),
    ]
    return Arg(valid, tuple((v, w) for v, w, _ in bad), tuple(n for _, _, n in bad))


def _families() -> Arg:
    return Arg(
        _pick(["x"], ["y", "z"], ["rx"], ["rxrz", "ry"], ["z+rx"], ("xy",)),
        (("xy", "type"), ([1], "type"), ([], "range"), (["w"], "choice"), (["xx"], "choice")),
    )


def _two_finger(terms: tuple[str, ...]) -> dict[str, Arg]:
    from dexgym.sdh2.objects import FAMILIES

    return {
        **_common(68 * 3.0, terms),
        "object": Arg(_pick("random", *FAMILIES), (("blob", "choice"), (3, "type"), (None, "type"))),
        "obs_mode": Arg(_pick("tactile", "state", "state+tactile"), (("pixels", "choice"), (None, "type"))),
        "friction": Arg(_uniform(0.5, 1.2), _bad_number(0.0, 100.0)),
        "grip_force_n": Arg(_uniform(2.0, 8.0), _bad_number(0.1, 1e6)),
        "start": Arg(_pick("grasped", "open"), (("closed", "choice"), (None, "type"))),
        "object_pos_noise_m": _vector(2, 0.004, 0.5),
        "mass_range_kg": _pair(0.04, 0.15, 100.0),
    }


def _arguments() -> dict[str, dict[str, Arg]]:
    grasp = _five_finger(_GRASP_TERMS, in_hand=False)
    hold = {
        **_five_finger(_HOLD_TERMS, in_hand=False),
        "grip_target_n": Arg(_uniform(1.0, 10.0), _bad_number(0.0, 1e6)),
        "disturbances": _disturbances(),
        "start_cache": Arg(_integer(0, 3), ((-1, "negative"), (2.5, "type"), (True, "type"), ("8", "type"))),
    }
    in_hand = {
        **_five_finger(_IN_HAND_TERMS, in_hand=True),
        "families": _families(),
        "translation_range_m": _pair(0.0, 0.005, 1.0),
        "rotation_range_rad": _pair(0.0, 0.15, 10.0),
        "start_offset_m": Arg(
            lambda rng: tuple(float(x) for x in rng.uniform(-0.002, 0.002, 3)),
            (((0.0, 0.0), "shape"), ((0.5, 0.0, 0.0), "range"), ((NAN, 0.0, 0.0), "nan"), (0.0, "type")),
        ),
        "start_cache": Arg(_integer(0, 3), ((-1, "negative"), (2.5, "type"), (True, "type"), ("8", "type"))),
    }
    rotate = {
        **_two_finger(_ROTATE_TERMS),
        "gamma_range_deg": _pair(2.0, 15.0, 100.0),
        "orientation_tolerance_deg": Arg(_uniform(0.2, 2.0), _bad_number(0.0, 1000.0)),
    }
    regrasp = {
        **_two_finger(_REGRASP_TERMS),
        "weights": Arg(
            _pick("random", (1.0, 0.0), (0.5, 0.5), (0.0, 2.0)),
            (
                ((0.0, 0.0), "degenerate"),
                ((-1.0, 1.0), "negative"),
                ("fixed", "choice"),
                ((1.0,), "shape"),
                ((NAN, 1.0), "nan"),
            ),
        ),
        "improvement": Arg(_uniform(0.1, 0.5), _bad_number(0.0, 1.0)),
    }
    return {
        "dexgym/Grasp-v0": grasp,
        "dexgym/HoldForce-v0": hold,
        **{i: in_hand for i in IN_HAND},
        "dexgym/TactileRotate-v0": rotate,
        "dexgym/TactileRegrasp-v0": regrasp,
        "dexgym/ReachGrasp-v0": _reach(_REACH_TERMS),
    }


#: env id -> argument -> :class:`Arg` (the fuzz's model of the documented API)
ARGUMENTS: dict[str, dict[str, Arg]] = _arguments()

#: documented combinations of valid values an id refuses: (argument, value, other argument, its values). A case
#: of otherwise valid values that has one is invalid in ``argument`` and the message must name both (the envs
#: check these after every single argument, so a case with another invalid value is refused for that one)
COMBINATIONS: dict[str, tuple[tuple[str, Any, str, tuple[Any, ...]], ...]] = {
    # seed 003's robust grasp synthesis needs a motor on every actuated joint (README, dexgym.envs.grasp_start)
    **{i: (("grasp", "robust", "hand", ("tendon3",)),) for i in FIVE_FINGER},
}
