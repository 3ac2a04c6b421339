"""Fuzz cases for dexgym's environments, as a new user would try them (``tests/test_fuzz.py``, ``benchmarks/fuzz.py``).

Four kinds of case, each with its own oracle:

* **Constructor calls** (:func:`constructor_cases`, :func:`run_constructor_case`): one of the 8 ids
  (:data:`ENV_IDS`) and one to three keyword arguments drawn from the documented API (README, the envs'
  docstrings), each either valid or -- at most one per call -- invalid in a named way (NaN, inf, negative,
  out of the documented range, wrong type, unknown choice or key, degenerate vector, a combination the env
  cannot run: a value the id refuses, an argument it refuses whatever the value, or two valid values it
  cannot run together, :data:`COMBINATIONS`). The oracle is this module's own table of what the
  documentation allows (:data:`ARGUMENTS`), not the envs' validation code.
  An invalid value must raise a ``ValueError``/``TypeError`` whose message names the argument (and the
  nested key); a valid call must build, reset and step with finite observations, rewards and info.
* **Episodes** (:func:`run_episode_case`): a whole episode of extreme actions (bang-bang, saturating,
  far out of range, alternating, random) on a default env; finite everything, an episode that ends.
* **Malformed actions, odd seeds and reset options** (:func:`run_call_case`): a NaN, inf, wrong shape
  or wrong type action must raise ``ValueError`` naming it; odd seeds and ``options`` either work or
  raise ``ValueError``/``TypeError`` naming ``seed``/``options``.
* **Copies** (:func:`run_copy_case`): a pickled and a deep-copied env step bit-identically to the original.

Every runner returns an :class:`Outcome` (``ok``, ``refused``, ``crash``, ``hang``, ``non_finite``,
``silent_accept``, ``bad_message``, ``false_refusal``) with a detail string.
"""

from __future__ import annotations

import copy
import math
import pickle
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

FIVE_FINGER = ("dexgym/Grasp-v0", "dexgym/HoldForce-v0")
IN_HAND = ("dexgym/Translate-v0", "dexgym/Rotate-v0", "dexgym/TranslateRotate-v0")
TWO_FINGER = ("dexgym/TactileRotate-v0", "dexgym/TactileRegrasp-v0")
REACH = ("dexgym/ReachGrasp-v0",)
#: the 8 ids
ENV_IDS = FIVE_FINGER + IN_HAND + TWO_FINGER + REACH

NAN, INF = float("nan"), float("inf")

#: outcomes that are failures of the envs (the targets: zero of each)
FAILURES = ("crash", "hang", "non_finite", "silent_accept", "bad_message", "false_refusal")


class Timeout(Exception):
    """A case ran past its time limit (a hang)."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`Timeout` in the main thread after ``seconds`` (SIGALRM; no limit where unavailable)."""
    if seconds <= 0 or not hasattr(signal, "SIGALRM"):
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Timeout(f"no result after {seconds:g} s")

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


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


# ---------------------------------------------------------------------- cases and outcomes
@dataclass
class Case:
    """One fuzz case: what to try and what the oracle expects."""

    kind: str
    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    invalid: str | None = None  # the argument whose value is invalid (None: every argument is valid)
    nested: str | None = None  # the nested key (a combination: the other argument) the error must name too
    why: str = ""  # the kind of invalidity (nan, inf, range, type, ...)
    seed: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        kw = ", ".join(f"{k}={v!r}" for k, v in self.kwargs.items())
        return f"{self.kind} {self.env_id}({kw})" + (f" [{self.why}: {self.invalid}]" if self.invalid else "")


@dataclass
class Outcome:
    case: Case
    outcome: str
    detail: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        return self.outcome in FAILURES


def constructor_cases(rng: np.random.Generator, n: int, env_ids: tuple[str, ...] = ENV_IDS) -> list[Case]:
    """``n`` constructor cases spread over ``env_ids``: 1-3 arguments, about 60 % with one invalid value."""
    cases = []
    for k in range(n):
        env_id = env_ids[k % len(env_ids)]
        table = ARGUMENTS[env_id]
        names = list(table)
        chosen = [names[i] for i in rng.choice(len(names), size=int(rng.integers(1, 4)), replace=False)]
        refused = [name for name in chosen if table[name].valid is None]
        if refused:  # an argument the id refuses whatever its value: the case's invalid one (at most one)
            chosen = [refused[0]] + [name for name in chosen if table[name].valid is not None]
        kwargs = {name: table[name].valid(rng) for name in chosen if table[name].valid is not None}
        case = Case("constructor", env_id, kwargs, seed=int(rng.integers(2**31)))
        if refused or rng.random() < 0.6:
            name = chosen[0]
            value, why, nested = table[name].draw_invalid(rng)
            kwargs[name] = value
            case.invalid, case.nested, case.why = name, nested, why
            if name == "render_mode" and not isinstance(value, str):
                # gym.make itself fails on a non-string render_mode (an AttributeError in Gymnasium's
                # registration.make, before any env code runs): such a call goes to the env class directly
                case.extra["direct"] = True
        if case.invalid is None:
            _mark_combination(case)
        cases.append(case)
    return cases


def _mark_combination(case: Case) -> None:
    """A case of valid values with a documented refused combination (:data:`COMBINATIONS`) is invalid."""
    for arg, value, other, values in COMBINATIONS.get(case.env_id, ()):
        mine, theirs = case.kwargs.get(arg), case.kwargs.get(other)
        if isinstance(mine, str) and mine == value and isinstance(theirs, str) and theirs in values:
            case.invalid, case.nested, case.why = arg, other, "combination"
            return


def _finite(x: Any) -> bool:
    """Whether every number in an observation / info value is finite (strings and None pass)."""
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, list | tuple):
        return all(_finite(v) for v in x)
    if isinstance(x, bool | np.bool_ | str | type(None)):
        return True
    if isinstance(x, int | float | np.number):
        return math.isfinite(float(x))
    if isinstance(x, np.ndarray):
        return x.dtype.kind not in "fc" or bool(np.all(np.isfinite(x)))
    return True


def _names(message: str, case: Case) -> bool:
    name = case.invalid or ""
    return name in message and (case.nested is None or case.nested in message)


def run_constructor_case(case: Case, steps: int = 3, timeout_s: float = 300.0, render: bool = False) -> Outcome:
    """Build the env; an invalid case must be refused naming the argument, a valid one must run finitely.

    ``render``: render one frame of valid cases with ``render_mode="rgb_array"`` (EGL; keep it off in a
    process that imports torch afterwards, see design/MEASURED.md).
    """
    import gymnasium as gym

    import dexgym  # noqa: F401 - registers the ids

    t0 = time.perf_counter()
    env = None
    try:
        with time_limit(timeout_s):
            try:
                if case.extra.get("direct"):
                    from gymnasium.envs.registration import load_env_creator

                    env = load_env_creator(gym.spec(case.env_id).entry_point)(**case.kwargs)
                else:
                    env = gym.make(case.env_id, **case.kwargs)
            except (ValueError, TypeError) as e:
                if case.invalid is None:
                    return Outcome(case, "false_refusal", f"{type(e).__name__}: {e}", time.perf_counter() - t0)
                ok = _names(str(e), case)
                return Outcome(case, "refused" if ok else "bad_message", f"{type(e).__name__}: {e}"[:300])
            if case.invalid is not None:
                # accepted: does it fail later (a late error is still a silent accept of the value)?
                detail = "accepted"
                try:
                    env.reset(seed=case.seed)
                    env.step(env.action_space.sample())
                except Exception as e:  # noqa: BLE001 - classified below
                    detail = f"accepted, then {type(e).__name__}: {e}"
                return Outcome(case, "silent_accept", detail[:300], time.perf_counter() - t0)
            out = _run_steps(env, case, steps, t0)
            if render and out.outcome == "ok" and case.kwargs.get("render_mode") == "rgb_array":
                frame = env.render()
                w, h = case.kwargs.get("width"), case.kwargs.get("height")
                if frame is None or (w is not None and frame.shape[1] != w) or (h is not None and frame.shape[0] < h):
                    return Outcome(case, "crash", f"render gave {None if frame is None else frame.shape}")
            return out
    except Timeout as e:
        return Outcome(case, "hang", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001 - any other exception is a crash
        return Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0)
    finally:
        if env is not None:
            env.close()


def _run_steps(env: Any, case: Case, steps: int, t0: float, policy: Callable | None = None) -> Outcome:
    obs, info = env.reset(seed=case.seed)
    if not (_finite(obs) and _finite(info)):
        return Outcome(case, "non_finite", "reset", time.perf_counter() - t0)
    space = env.action_space
    space.seed(case.seed)
    n = 0
    for n in range(1, steps + 1):  # noqa: B007 - reported
        action = space.sample() if policy is None else policy(n, space)
        obs, reward, terminated, truncated, info = env.step(action)
        if not (_finite(obs) and _finite(reward) and _finite(info)):
            bad = [k for k, v in info.items() if not _finite(v)]
            return Outcome(case, "non_finite", f"step {n}: info keys {bad}", time.perf_counter() - t0)
        if not env.observation_space.contains(obs):
            return Outcome(case, "non_finite", f"step {n}: observation outside the observation space")
        if terminated or truncated:
            break
    return Outcome(case, "ok", f"{n} steps", time.perf_counter() - t0)


# ---------------------------------------------------------------------- episodes of extreme actions
POLICIES = ("random", "bang_bang", "saturate_high", "saturate_low", "far_out_of_range", "alternate", "zeros")


def extreme_policy(name: str, seed: int) -> Callable[[int, Any], np.ndarray]:
    """An action sequence that stresses the physics (all within or beyond [-1, 1]; the envs clip)."""
    rng = np.random.default_rng(seed)

    def act(k: int, space: Any) -> np.ndarray:
        shape = space.shape
        if name == "random":
            return rng.uniform(-1.0, 1.0, shape).astype(np.float32)
        if name == "bang_bang":
            return rng.choice([-1.0, 1.0], shape).astype(np.float32)
        if name == "saturate_high":
            return np.ones(shape, np.float32)
        if name == "saturate_low":
            return -np.ones(shape, np.float32)
        if name == "far_out_of_range":
            return rng.choice([-1e6, 1e6, 3.0, -7.5], shape).astype(np.float32)
        if name == "alternate":
            return np.full(shape, 1.0 if k % 2 else -1.0, np.float32)
        return np.zeros(shape, np.float32)

    return act


def episode_cases(rng: np.random.Generator, n: int, env_ids: tuple[str, ...] = ENV_IDS) -> list[Case]:
    """``n`` whole episodes of extreme actions over ``env_ids`` (each with a policy and a seed)."""
    cases = []
    for k in range(n):
        env_id = env_ids[k % len(env_ids)]
        policy = POLICIES[int(rng.integers(len(POLICIES)))]
        kwargs = {"control": "torque"} if rng.random() < 0.3 else {}
        cases.append(Case("episode", env_id, kwargs, seed=int(rng.integers(2**31)), extra={"policy": policy}))
    return cases


def run_episode_case(case: Case, timeout_s: float = 600.0) -> Outcome:
    """A whole episode (to its end) under an extreme policy: no exception, everything finite."""
    import gymnasium as gym

    import dexgym  # noqa: F401

    t0 = time.perf_counter()
    env = None
    try:
        with time_limit(timeout_s):
            env = gym.make(case.env_id, **case.kwargs)
            out = _run_steps(env, case, 10**6, t0, extreme_policy(case.extra["policy"], case.seed))
            out.detail += f" ({case.extra['policy']})"
            return out
    except Timeout as e:
        return Outcome(case, "hang", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001
        return Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0)
    finally:
        if env is not None:
            env.close()


# ---------------------------------------------------------------------- malformed calls
def _malformed_actions(n_act: int) -> list[tuple[Any, str]]:
    nan = np.zeros(n_act)
    nan[0] = NAN
    inf = np.zeros(n_act)
    inf[-1] = INF
    return [
        (nan, "nan"),
        (inf, "inf"),
        (np.zeros(n_act + 1), "shape"),
        (np.zeros((1, n_act)), "shape"),
        ([0.0] * max(1, n_act - 1), "shape"),
        (None, "type"),
        ("up", "type"),
        (np.array(["a"] * n_act), "type"),
        (np.zeros(0), "shape"),
    ]


ODD_SEEDS: tuple[tuple[Any, bool], ...] = (
    (0, True),
    (2**32 - 1, True),
    (2**63 - 1, True),
    (np.int64(7), True),
    (None, True),
    (-1, False),
    (1.5, False),
    ("7", False),
)


def _odd_options(env_id: str) -> list[tuple[Any, bool]]:
    out: list[tuple[Any, bool]] = [(None, True), ({}, True), ("string", False), (5, False), ({"bogus": 1}, False)]
    if env_id in IN_HAND:
        out += [({"command": np.zeros(6)}, True), ({"command": [0.0, 1.0]}, False), ({"command": "x"}, False)]
        out += [({"command": [NAN] * 6}, False)]
    if env_id == "dexgym/TactileRotate-v0":
        out += [({"gamma_d_deg": 10.0}, True), ({"gamma_d_deg": "x"}, False), ({"gamma_d_deg": NAN}, False)]
    if env_id == "dexgym/TactileRegrasp-v0":
        out += [({"weights": (1.0, 0.0)}, True), ({"weights": (0.0, 0.0)}, False), ({"weights": "x"}, False)]
    if env_id in TWO_FINGER:
        out += [({"object": "disc"}, True), ({"object": "blob"}, False)]
    if env_id in REACH:  # reset(options={"object_pose": (x, y, yaw)}): anywhere on the outer region
        out += [({"object_pose": (0.6, 0.05, 0.5)}, True), ({"object_pose": (0.45, -0.2, -3.0)}, True)]
        out += [({"object_pose": (0.0, 0.0, 0.0)}, False), ({"object_pose": (0.6, NAN, 0.0)}, False)]
        out += [({"object_pose": (0.6, 0.0)}, False), ({"object_pose": "x"}, False)]
    return out


def call_cases(env_ids: tuple[str, ...] = ENV_IDS) -> list[Case]:
    """Per id: every malformed action, odd seed and reset option (one case each)."""
    cases = []
    for env_id in env_ids:
        n_act = 4 if env_id in TWO_FINGER else 15
        for k, (_, why) in enumerate(_malformed_actions(n_act)):
            cases.append(Case("malformed_action", env_id, why=why, invalid="action", extra={"index": k}))
        for k, (_, ok) in enumerate(ODD_SEEDS):
            cases.append(Case("seed", env_id, invalid=None if ok else "seed", extra={"index": k}))
        for k, (_, ok) in enumerate(_odd_options(env_id)):
            cases.append(Case("options", env_id, invalid=None if ok else "options", extra={"index": k}))
    return cases


def run_call_cases(cases: list[Case], timeout_s: float = 300.0) -> list[Outcome]:
    """Run :func:`call_cases` (one env per id, reused across its cases)."""
    import gymnasium as gym

    import dexgym  # noqa: F401

    envs: dict[str, Any] = {}
    out = []
    for case in cases:
        t0 = time.perf_counter()
        try:
            with time_limit(timeout_s):
                env = envs.get(case.env_id)
                if env is None:
                    env = envs[case.env_id] = gym.make(case.env_id)
                out.append(_run_call(env, case, t0))
        except Timeout as e:
            out.append(Outcome(case, "hang", str(e), time.perf_counter() - t0))
        except Exception as e:  # noqa: BLE001
            out.append(Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0))
    for env in envs.values():
        env.close()
    return out


def _run_call(env: Any, case: Case, t0: float) -> Outcome:
    k = case.extra["index"]
    if case.kind == "malformed_action":
        env.reset(seed=0)
        action = _malformed_actions(env.action_space.shape[0])[k][0]
        try:
            env.step(action)
        except (ValueError, TypeError) as e:
            ok = "action" in str(e)
            return Outcome(case, "refused" if ok else "bad_message", f"{type(e).__name__}: {e}"[:300])
        return Outcome(case, "silent_accept", f"action {action!r} stepped", time.perf_counter() - t0)
    if case.kind == "seed":
        value = ODD_SEEDS[k][0]
        return _try_reset(env, case, {"seed": value}, "seed", t0)
    value = _odd_options(case.env_id)[k][0]
    return _try_reset(env, case, {"seed": 0, "options": value}, "options", t0)


def _try_reset(env: Any, case: Case, kwargs: dict[str, Any], name: str, t0: float) -> Outcome:
    try:
        obs, info = env.reset(**kwargs)
    except (ValueError, TypeError) as e:
        if case.invalid is None:
            return Outcome(case, "false_refusal", f"{type(e).__name__}: {e}"[:300])
        # Gymnasium's own seeding refuses bad seeds ("Seed must be a non-negative integer")
        ok = name in str(e).lower() or "options" in str(e)
        return Outcome(case, "refused" if ok else "bad_message", f"{type(e).__name__}: {e}"[:300])
    if case.invalid is not None:
        return Outcome(case, "silent_accept", f"reset({kwargs!r}) accepted", time.perf_counter() - t0)
    if not (_finite(obs) and _finite(info)):
        return Outcome(case, "non_finite", "reset", time.perf_counter() - t0)
    obs, reward, *_ = env.step(env.action_space.sample())
    if not (_finite(obs) and _finite(reward)):
        return Outcome(case, "non_finite", "step after reset", time.perf_counter() - t0)
    return Outcome(case, "ok", "", time.perf_counter() - t0)


# ---------------------------------------------------------------------- copies
def run_copy_case(case: Case, steps: int = 5, timeout_s: float = 300.0) -> Outcome:
    """A pickled and a deep-copied env, from the same state, step bit-identically to the original."""
    import gymnasium as gym

    import dexgym  # noqa: F401

    t0 = time.perf_counter()
    try:
        with time_limit(timeout_s):
            env = gym.make(case.env_id, **case.kwargs)
            env.reset(seed=case.seed)
            copies = {"pickle": pickle.loads(pickle.dumps(env)), "deepcopy": copy.deepcopy(env)}
            rng = np.random.default_rng(case.seed)
            for k in range(steps):
                action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
                ref = env.step(action)
                for name, other in copies.items():
                    got = other.step(action)
                    if not _same(ref[0], got[0]) or ref[1] != got[1]:
                        return Outcome(case, "crash", f"{name} copy differs at step {k}", time.perf_counter() - t0)
            return Outcome(case, "ok", "", time.perf_counter() - t0)
    except Timeout as e:
        return Outcome(case, "hang", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001
        return Outcome(case, "crash", f"{type(e).__name__}: {e}"[:300], time.perf_counter() - t0)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))


# ---------------------------------------------------------------------- experts under sensor imperfections
#: (expert, env id, env kwargs): every registered expert on every id it solves (the tendon hand's expert on tendon3)
EXPERT_ROWS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("grasp_qp", "dexgym/Grasp-v0", {}),
    ("hold_qp", "dexgym/HoldForce-v0", {}),
    ("hold_settle", "dexgym/HoldForce-v0", {}),
    ("tendon_grip", "dexgym/Grasp-v0", {"hand": "tendon3"}),
    ("tendon_grip", "dexgym/HoldForce-v0", {"hand": "tendon3"}),
    ("sensitivity_planner", "dexgym/Translate-v0", {}),
    ("sensitivity_planner", "dexgym/Rotate-v0", {}),
    ("sensitivity_planner", "dexgym/TranslateRotate-v0", {}),
    ("tactile_two_finger", "dexgym/TactileRotate-v0", {}),
    ("tactile_two_finger", "dexgym/TactileRegrasp-v0", {}),
    # seed 003's scheme, from the start it is made for (README: best with grasp="robust")
    ("robust_grasp", "dexgym/Grasp-v0", {"grasp": "robust"}),
    ("robust_grasp", "dexgym/HoldForce-v0", {"grasp": "robust"}),
    ("nf_reach_grasp", "dexgym/ReachGrasp-v0", {}),
    ("reach_grasp_linear", "dexgym/ReachGrasp-v0", {}),
    ("reach_grasp_demo", "dexgym/ReachGrasp-v0", {}),
)

#: the sensor imperfections of the issue's target (noise 0.02-0.2 N, dead fraction 0.2, latency 2), and none
IMPERFECTIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("clean", {}),
    ("noise 0.02 N", {"noise_std_n": 0.02}),
    ("noise 0.05 N", {"noise_std_n": 0.05}),
    ("noise 0.1 N", {"noise_std_n": 0.1}),
    ("noise 0.2 N", {"noise_std_n": 0.2}),
    ("dead 0.2", {"dead_fraction": 0.2}),
    ("latency 2", {"latency_steps": 2}),
)


def run_expert_episode(
    expert: str, env_id: str, kwargs: dict[str, Any], tactile: dict[str, Any], seed: int, timeout_s: float = 900.0
) -> dict[str, Any]:
    """One expert episode under a sensor imperfection: success, the statuses it reported, any exception."""
    import gymnasium as gym

    import dexgym  # noqa: F401
    from dexgym.experts import make_expert

    t0 = time.perf_counter()
    out: dict[str, Any] = {"expert": expert, "env": env_id, "tactile": tactile, "seed": seed, "statuses": {}}
    try:
        with time_limit(timeout_s):
            env = gym.make(env_id, **kwargs, tactile=dict(tactile))
            policy = make_expert(expert, env)
            obs, info = env.reset(seed=seed)
            policy.reset(seed)
            done, steps = False, 0
            while not done:
                action = policy.act(obs, info)
                a = np.asarray(action)
                if a.shape != env.action_space.shape or not np.all(np.isfinite(a)):
                    raise ValueError(f"expert returned an invalid action {a!r}")
                obs, reward, terminated, truncated, info = env.step(action)
                status = str(policy.diagnostics.get("status", "none"))
                out["statuses"][status] = out["statuses"].get(status, 0) + 1
                done = terminated or truncated
                steps += 1
            out.update(outcome="ok", success=bool(info["is_success"]), steps=steps)
            env.close()
    except Timeout as e:
        out.update(outcome="hang", success=False, detail=str(e))
    except Exception as e:  # noqa: BLE001 - an expert must not raise: reported
        out.update(outcome="crash", success=False, detail=f"{type(e).__name__}: {e}"[:300])
    out["seconds"] = time.perf_counter() - t0
    return out


__all__ = [
    "ARGUMENTS",
    "COMBINATIONS",
    "ENV_IDS",
    "EXPERT_ROWS",
    "FAILURES",
    "IMPERFECTIONS",
    "Case",
    "Outcome",
    "call_cases",
    "constructor_cases",
    "episode_cases",
    "run_call_cases",
    "run_constructor_case",
    "run_copy_case",
    "run_episode_case",
    "run_expert_episode",
]
