"""The valid keyword arguments of every dexgym environment, in one place (typed, with ranges).

Each environment checks its constructor arguments here before it builds anything: a bad value raises
:class:`~dexgym.arguments.ArgumentError` (a ``ValueError``; a wrong type also a ``TypeError``) naming the
argument, the value and what is valid. Nested option dicts have schemas of their own: ``tactile``
(:data:`dexgym.tactile.TACTILE_SCHEMA`), ``disturbances`` (:data:`DISTURBANCE_SCHEMAS`) and
``reward_weights`` (the task's own terms, finite and non-negative: a term's sign is the task's).

Ranges beyond the plainly physical (finite, non-negative, positive) and why:

* ``frame_skip`` <= 100: a control period of at most 0.2 s, the shortest schedule of any task (the
  Grasp support drops in 0.2 s; HoldForce pulses last 0.2 s).
* ``friction`` <= 5: coefficients of real materials lie below ~2.
* ``object_pos_noise_m`` <= 5 cm per axis (the five-finger tasks): beyond that the object starts
  inside the fingers or out of their reach; ``object_yaw_noise_rad`` <= pi.
* ``width``, ``height`` <= 4096 pixels (the offscreen buffer is sized to them).
* ``episode_seconds`` <= 3600 s; ``tactile["latency_steps"]`` below the episode's length, and
  ``tactile["contact_threshold_n"]`` below what a full pad can read (``full_scale_n`` x taxels).

Combinations an env cannot run are refused when it is made (:func:`refuse`), e.g. the in-hand tasks
with the box or with the tendon hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dexgym.arguments import (
    ArgumentError,
    Boolean,
    Choice,
    Custom,
    Integer,
    Interval,
    Nullable,
    Real,
    Spec,
    Vector,
    Weights,
    check_kwargs,
    fail,
)
from dexgym.envs.start_cache import START_CACHE_ARG
from dexgym.hands.builder import CONTROL_MODES
from dexgym.hands.library import HANDS
from dexgym.hands.model import HandModel
from dexgym.objects import OBJECTS, ObjectSpec
from dexgym.tactile import TactileOptions

#: the control periods a task may run at: frame_skip physics steps per control step
FRAME_SKIP = Integer(1, 100, unit="physics steps per control step")
EPISODE_SECONDS = Nullable(Real(0.0, 3600.0, low_open=True, unit="s"), "the task's default")
PIXELS = Integer(1, 4096, unit="pixels")


def _hand(name: str, value: Any) -> str | HandModel:
    if isinstance(value, HandModel):
        return value
    return Choice(tuple(HANDS)).check(name, value)


def _object(name: str, value: Any) -> str | ObjectSpec:
    if isinstance(value, ObjectSpec):
        return value
    return Choice(tuple(OBJECTS)).check(name, value)


def _tactile(name: str, value: Any) -> TactileOptions:
    if value is None or isinstance(value, TactileOptions | Mapping):
        return TactileOptions.from_kwargs(value)
    fail(name, value, "None, a dict of tactile options or a TactileOptions", type_error=True)


def reward_weights_spec(terms: Mapping[str, float]) -> Spec:
    """``reward_weights``: None or a dict of some of the task's terms to finite weights >= 0."""
    return Nullable(Weights(tuple(terms)), "the task's weights")


#: DexHandEnv's constructor arguments (``reward_weights`` is added per task: its terms)
BASE_SCHEMA: dict[str, Spec] = {
    "hand": Custom(_hand, f"one of {sorted(HANDS)} or a HandModel"),
    "object": Custom(_object, f"one of {sorted(OBJECTS)} or an ObjectSpec"),
    "obs_mode": Choice(("state", "tactile", "state+tactile")),
    "control": Choice(tuple(CONTROL_MODES)),
    "tactile": Custom(_tactile, "None, a dict of tactile options or a TactileOptions"),
    "frame_skip": FRAME_SKIP,
    "friction": Real(0.0, 5.0),
    "flat_obs": Boolean(),
    "object_pos_noise_m": Vector(3, 0.0, 0.05, unit="m"),
    "object_yaw_noise_rad": Real(0.0, math.pi, unit="rad"),
    "mass_noise": Real(0.0, 1.0, high_open=True, unit="relative half-width"),
    "slip_speed_threshold": Real(0.0, 10.0, unit="m/s"),
    "quality_info": Boolean(),
    "noslip": Nullable(Boolean(), "the task's default"),
    "render_mode": Nullable(Choice(("rgb_array",))),
    "width": PIXELS,
    "height": PIXELS,
    "episode_seconds": EPISODE_SECONDS,
}


def check_arguments(schema: Mapping[str, Spec], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every argument of ``values`` checked by its spec (all must be in ``schema``)."""
    return {k: schema[k].check(k, v) for k, v in values.items()}


def refuse(env_name: str, argument: str, value: Any, reason: str) -> None:
    """Refuse a combination the env cannot run: ``ArgumentError`` naming the argument and why."""
    raise ArgumentError(f"{env_name} cannot run {argument}={value!r}: {reason}")


def check_episode(name: str, episode_seconds: float, dt: float, tactile: TactileOptions, n_taxels: int) -> int:
    """Cross-checks once the control period is known; returns the episode's length in control steps.

    The episode must last at least one control step; the tactile latency must be shorter than the
    episode (else the pads never report); the contact threshold must be below a full pad's reading.
    """
    steps = int(round(episode_seconds / dt))
    if steps < 1:
        raise ArgumentError(
            f"{name}: episode_seconds={episode_seconds!r} is shorter than one control step of {dt:g} s "
            "(frame_skip x timestep); expected a longer episode or a smaller frame_skip"
        )
    if tactile.latency_steps >= steps:
        fail(
            "tactile['latency_steps']",
            tactile.latency_steps,
            f"fewer control steps than the episode has ({steps}): the pads would never report",
        )
    full = tactile.full_scale_n * n_taxels
    if tactile.contact_threshold_n >= full:
        fail(
            "tactile['contact_threshold_n']",
            tactile.contact_threshold_n,
            f"a force below what a full pad reads (full_scale_n x {n_taxels} taxels = {full:g} N)",
        )
    return steps


def check_seed(seed: Any) -> int | None:
    """``reset(seed=...)``: None or a non-negative integer (numpy integers accepted, returned as ``int``)."""
    if seed is None:
        return None
    return Integer(0, unit="a random seed").check("seed", seed)


def as_action(action: Any, shape: tuple[int, ...], name: str = "action") -> np.ndarray:
    """An action as a float64 array of ``shape``; anything that is not numbers of that shape is refused."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        fail(name, action, f"numbers of shape {shape} in [-1, 1]", type_error=True)
    if a.shape != shape:
        raise ArgumentError(f"{name} has shape {a.shape}; expected {shape}")
    return a


def check_reset_options(env_name: str, options: Any, known: Sequence[str]) -> dict[str, Any]:
    """``reset(options=...)``: None or a dict of the env's known option names (returned as a dict)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        fail("options", options, f"None or a dict of reset options (some of {sorted(known)})", type_error=True)
    unknown = [k for k in options if k not in known]
    if unknown:
        raise ArgumentError(
            f"{env_name}.reset: options has unknown key(s) {sorted(map(str, unknown))}; "
            f"expected some of {sorted(known)}"
        )
    return dict(options)


# ---------------------------------------------------------------------- the two-finger tasks (seed 004)
def _two_finger_object(name: str, value: Any) -> Any:
    from dexgym.sdh2.objects import FAMILIES, UnknownObject

    if isinstance(value, UnknownObject):
        return value
    return Choice(("random", *FAMILIES)).check(name, value)


def _two_finger_tactile(name: str, value: Any) -> TactileOptions:
    """The SDH2 pads' options: the user's over the pads' defaults (12 bits over 0-3 N)."""
    from dexgym.sdh2.pad import SDH2_TACTILE_DEFAULTS

    if isinstance(value, TactileOptions):
        return value
    if value is not None and not isinstance(value, Mapping):
        fail(name, value, "None, a dict of tactile options or a TactileOptions", type_error=True)
    return TactileOptions.from_kwargs({**SDH2_TACTILE_DEFAULTS, **dict(value or {})})


#: TactileTwoFingerEnv's constructor arguments (``reward_weights`` per task)
TWO_FINGER_SCHEMA: dict[str, Spec] = {
    "object": Custom(_two_finger_object, "'random', a family of dexgym.sdh2.objects.FAMILIES or an UnknownObject"),
    "obs_mode": Choice(("tactile", "state", "state+tactile")),
    "control": Choice(tuple(CONTROL_MODES)),
    "tactile": Custom(_two_finger_tactile, "None, a dict of tactile options or a TactileOptions"),
    "frame_skip": FRAME_SKIP,
    "friction": Real(0.0, 5.0, low_open=True),
    # the blind grasp reaches 0.5-16 N on the shipped objects (measured: 20 N fails 1 draw in 4, and a
    # failing draw costs a slow full closing); below 0.5 N the pads barely register it
    "grip_force_n": Real(0.5, 15.0, unit="N"),
    "start": Choice(("grasped", "open")),
    "start_cache": START_CACHE_ARG,
    "flat_obs": Boolean(),
    "object_pos_noise_m": Vector(2, 0.0, 0.02, unit="m"),
    "object_yaw_noise_rad": Real(0.0, math.pi, unit="rad"),
    "mass_range_kg": Interval(Real(0.0, 1.0, low_open=True, unit="kg")),
    "slip_speed_threshold": Real(0.0, 10.0, unit="m/s"),
    "render_mode": Nullable(Choice(("rgb_array",))),
    "width": PIXELS,
    "height": PIXELS,
    "episode_seconds": EPISODE_SECONDS,
}


# ---------------------------------------------------------------------- HoldForce's disturbances
def _count_range(name: str, value: Any) -> tuple[int, int] | int:
    spec = Integer(0, 100, unit="pulses")
    if isinstance(value, list | tuple) and len(value) == 2:
        lo, hi = spec.check(f"{name}[0]", value[0]), spec.check(f"{name}[1]", value[1])
        if lo > hi:
            fail(name, value, "a count or (low, high) counts with low <= high, in [0, 100]")
        return (lo, hi)
    return spec.check(name, value)


def _angles(name: str, value: Any) -> tuple[float, ...]:
    expected = "a non-empty list of finite angles within +-3600 (deg)"
    if not isinstance(value, list | tuple) or not value:
        fail(name, value, expected, type_error=not isinstance(value, list | tuple))
    return tuple(Real(-3600.0, 3600.0).check(f"{name}[{i}]", v) for i, v in enumerate(value))


_TIME = Real(0.0, 3600.0, unit="s")
_DURATION = Real(0.0, 3600.0, low_open=True, unit="s")

#: family -> parameter -> spec; a range parameter takes a number or (low, high), drawn per episode
DISTURBANCE_SCHEMAS: dict[str, dict[str, Spec]] = {
    "mass": {
        "start_s": Interval(_TIME, scalar=True),
        "ramp_s": Interval(_DURATION, scalar=True),
        # the mass is scaled, never removed or made negative (<= 10x: the grasp cannot carry more)
        "scale": Interval(Real(0.0, 10.0, low_open=True), scalar=True),
    },
    "wrench": {
        "count": Custom(_count_range, "a count or (low, high) counts with low <= high, in [0, 100]"),
        # any finite force: beyond what the grasp holds the object is dropped (or the physics
        # diverges, which the step reports as info["physics_diverged"])
        "force_n": Interval(Real(0.0, unit="N"), scalar=True),
        "duration_s": Interval(_DURATION, scalar=True),
        "window_s": Interval(_TIME, scalar=True),
    },
    "carry": {
        "amplitude_m": Interval(Real(0.0, 1.0, unit="m"), scalar=True),
        "frequency_hz": Interval(Real(0.0, 10.0, low_open=True, unit="Hz"), scalar=True),
    },
    "turn": {
        "axis_palm": Vector(3, unit="palm frame", nonzero=True),
        "angles_deg": Custom(_angles, "a non-empty list of finite angles within +-3600 (deg)"),
        "dwell_s": _DURATION,
        "step_s": _TIME,
        "rate_deg_s": Real(-3600.0, 3600.0, unit="deg/s"),
        "tilt_axis_palm": Vector(3, unit="palm frame", nonzero=True),
        "tilt_deg": Real(-3600.0, 3600.0, unit="deg"),
        "tilt_s": _TIME,
    },
}


def check_disturbances(value: Any, defaults: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """HoldForce's ``disturbances``: family names, or a dict family -> parameter overrides.

    Returns family -> its full parameters (the defaults with the checked overrides).
    """
    expected = f"a list of some of {sorted(defaults)}, or a dict of them to parameter overrides"
    if isinstance(value, str):
        value = (value,)
    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, list | tuple):
        items = [(name, None) for name in value]
    else:
        fail("disturbances", value, expected, type_error=True)
    out: dict[str, dict[str, Any]] = {}
    for name, overrides in items:
        if not isinstance(name, str) or name not in defaults:
            raise ArgumentError(
                f"disturbances: {name!r} is not a disturbance family; expected some of {sorted(defaults)}"
            )
        if overrides is not None and not isinstance(overrides, Mapping):
            fail(f"disturbances[{name!r}]", overrides, "None or a dict of parameter overrides", type_error=True)
        schema = DISTURBANCE_SCHEMAS[name]
        checked = check_kwargs(f"disturbances[{name!r}]", overrides or {}, schema)
        # the canonical types (tuples for ranges); the defaults are checked too
        params = {k: schema[k].check(f"disturbances[{name!r}][{k!r}]", v) for k, v in defaults[name].items()}
        params.update(checked)
        out[name] = params
    return out


__all__ = [
    "BASE_SCHEMA",
    "DISTURBANCE_SCHEMAS",
    "EPISODE_SECONDS",
    "FRAME_SKIP",
    "PIXELS",
    "TWO_FINGER_SCHEMA",
    "as_action",
    "check_seed",
    "check_arguments",
    "check_disturbances",
    "check_episode",
    "check_reset_options",
    "refuse",
    "reward_weights_spec",
]
