"""The experiments of seed 001 on the ``tendon3`` hand: squeeze-and-release cycles (section 5.2) and lifts (section 6).

The rig (:class:`PolyhedronRig`): the hand, mounted as in the tasks, around a polyhedral object -- the
``box`` (50 x 50 x 100 mm, 150 g) standing on the apparatus' base, turned 45 deg about its vertical
axis so that one vertical edge rests against the palm and the thumb and the two fingers press on
two faces (the orientation in which the underactuated fingers hold a box on their pads; face-on,
the fingertips roll round its front edges). Control is the screw torque T (torque mode), sampled at
``sample_hz``.

:func:`squeeze_release_cycles` (section 5.2): "the hand closed the fingers on the object to reach
maximum contact force and then release[d] this force gradually until fingers are separated from the
object", the object standing on the base "to neglect the effect of the object's weight"; repeated
for cycles of different durations. Each cycle ramps T linearly from 0 to its peak over ``rise``
(a random fraction 0.35-0.65 of the cycle), then back to 0, and rests 0.3 s (fingers open); peaks
and durations are drawn per cycle. Recorded per sample: T (the actuator's torque, which the paper
measured through the screw's axial load), the three pads' normal totals (the FlexiForce normal
readings: the network's targets), their tangential channel, the joint angles, the pads' centroids
(for eq. 6's contact points), the solver's fingertip normal forces and the loading phase.

:func:`lift_trials` (section 6): grasp at a hold torque, then the base drops away and the object's
weight acts (as in Grasp-v0); whether the object *slips* (moves more than ``slip_distance_m`` from
where it was held before the base dropped, within ``window_s``) is the ground truth for the slip
detector.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from dexgym.envs.base import DexHandEnv

#: yaw (rad) of the polyhedral object in the rig: a vertical edge against the palm
POLYHEDRON_YAW_RAD = np.pi / 4


class PolyhedronRig(DexHandEnv):
    """The apparatus of seed 001's experiments: ``tendon3`` around an object on a removable base.

    Args:
        yaw_rad: the object's yaw about the vertical (default 45 deg: an edge against the palm).
        release_s: time at which the base drops 5 cm over 0.2 s (``None``: it stays; section 5.2).
        **kwargs: :class:`DexHandEnv` arguments (default ``hand="tendon3"``, ``object="box"``,
            ``control="torque"``, no pose or mass noise, no grasp-quality info).
    """

    episode_seconds = 60.0

    def __init__(self, yaw_rad: float = POLYHEDRON_YAW_RAD, release_s: float | None = None, **kwargs: Any) -> None:
        defaults = {
            "hand": "tendon3",
            "object": "box",
            "control": "torque",
            "object_pos_noise_m": (0.0, 0.0, 0.0),
            "object_yaw_noise_rad": 0.0,
            "mass_noise": 0.0,
            "quality_info": False,
        }
        super().__init__(**{**defaults, **kwargs})
        if self.hand.tendon_actuators.size != 1 or self.hand.n_actuators != 1:
            raise ValueError(f"the rig needs a hand with one tendon actuator (hand='tendon3'), not {self.hand.name!r}")
        self.yaw_rad = float(yaw_rad)
        self.release_s = None if release_s is None else float(release_s)
        self._support_z0 = 0.0

    def _draw_object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = super()._draw_object_pose()
        extra = np.array([np.cos(self.yaw_rad / 2), 0.0, 0.0, np.sin(self.yaw_rad / 2)])
        w1, x1, y1, z1 = extra
        w2, x2, y2, z2 = quat
        quat = np.array(
            [
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ]
        )
        return pos, quat

    def _after_reset(self) -> None:
        self._support_z0 = float(self.data.mocap_pos[self.scene.support_mocap, 2])

    def _before_physics(self) -> None:
        if self.release_s is None:
            return
        frac = min(1.0, max(0.0, (self.data.time + self.dt - self.release_s) / 0.2))
        self.data.mocap_pos[self.scene.support_mocap, 2] = self._support_z0 - 0.05 * frac

    def screw_torque(self) -> float:
        """The actuator torque T (N m) applied in the last step."""
        return float(self.data.actuator_force[self.scene.actuator_id[0]])


@dataclass
class ForceDataset:
    """Samples of the squeeze-and-release experiment (one row per sample).

    Attributes:
        time_s: (n,) sample times (s, from the first cycle's start).
        torque_nm: (n,) actuator torque T (N m): the network's input.
        normal_n: (n, n_fingers) pad normal totals (N): the network's targets.
        tangential_n: (n, n_fingers, 3) pads' tangential channel (fingertip frames, N).
        solver_normal_n: (n, n_fingers) the solver's fingertip normal forces (N).
        joint_pos: (n, n_joints) joint angles (rad).
        centroid_tip: (n, n_fingers, 3) pad centroids (fingertip frames, m; 0 without contact).
        phase: (n,) +1 while T rises (squeeze), -1 while it falls (release), 0 at rest.
        cycle: (n,) index of the cycle each sample belongs to.
        cycles: per cycle ``(duration_s, peak_torque_nm)``.
        meta: how it was made.
    """

    time_s: np.ndarray
    torque_nm: np.ndarray
    normal_n: np.ndarray
    tangential_n: np.ndarray
    solver_normal_n: np.ndarray
    joint_pos: np.ndarray
    centroid_tip: np.ndarray
    phase: np.ndarray
    cycle: np.ndarray
    cycles: list[tuple[float, float]] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.torque_nm)

    def subset(self, index: np.ndarray) -> ForceDataset:
        """The samples at ``index`` (same metadata)."""
        keys = ("time_s", "torque_nm", "normal_n", "tangential_n", "solver_normal_n", "joint_pos", "centroid_tip")
        parts = {k: getattr(self, k)[index] for k in keys}
        return ForceDataset(
            **parts, phase=self.phase[index], cycle=self.cycle[index], cycles=self.cycles, meta=self.meta
        )


def _cycle_profile(duration_s: float, peak_nm: float, rise: float, rest_s: float, dt: float) -> np.ndarray:
    """T(t) of one cycle: linear rise to the peak, linear release to 0, then rest (one value per step)."""
    n = int(round(duration_s / dt))
    t = (np.arange(n) + 1) * dt
    t_peak = rise * duration_s
    profile = np.where(t <= t_peak, peak_nm * t / t_peak, peak_nm * (duration_s - t) / (duration_s - t_peak))
    return np.concatenate([np.clip(profile, 0.0, None), np.zeros(int(round(rest_s / dt)))])


def squeeze_release_cycles(
    n_samples: int = 2599,
    seed: int = 0,
    sample_hz: float = 50.0,
    durations_s: tuple[float, float] = (2.0, 7.0),
    peak_torque_nm: tuple[float, float] = (0.07, 0.1),
    rest_s: float = 0.3,
    tactile: dict | None = None,
) -> ForceDataset:
    """Seed 001, section 5.2: squeeze-and-release cycles of different durations on the object on its base.

    Args:
        n_samples: samples to record (the paper's 2599).
        seed: seeds the cycle durations, peaks and rise fractions.
        sample_hz: sampling (= control) rate; must divide the 500 Hz physics rate.
        durations_s: range of the cycle durations (s).
        peak_torque_nm: range of the cycle peaks (N m).
        rest_s: pause with the fingers open after each cycle (s).
        tactile: the pads' sensor options (noise, quantisation, ...; see :class:`~dexgym.tactile.TactileOptions`).
    """
    if not (isinstance(n_samples, int | np.integer) and n_samples >= 10):
        raise ValueError(f"n_samples={n_samples!r} must be an integer >= 10")
    frame_skip = 500.0 / float(sample_hz)
    if abs(frame_skip - round(frame_skip)) > 1e-9 or round(frame_skip) < 1:
        raise ValueError(f"sample_hz={sample_hz!r} must divide the 500 Hz physics rate")
    lo, hi = durations_s
    if not 0 < lo <= hi:
        raise ValueError(f"durations_s={durations_s!r} must be 0 < low <= high (s)")
    plo, phi = peak_torque_nm
    if not 0 < plo <= phi:
        raise ValueError(f"peak_torque_nm={peak_torque_nm!r} must be 0 < low <= high (N m)")
    rig = PolyhedronRig(frame_skip=int(round(frame_skip)), tactile=tactile)
    if plo > rig.hand.actuators[0].torque_limit_nm or phi > rig.hand.actuators[0].torque_limit_nm:
        raise ValueError(
            f"peak_torque_nm={peak_torque_nm!r} exceeds the screw's {rig.hand.actuators[0].torque_limit_nm} N m"
        )
    rng = np.random.default_rng(seed)
    obs, _ = rig.reset(seed=seed)
    dt = rig.dt
    rows: dict[str, list] = {k: [] for k in ("t", "T", "fn", "ft", "fs", "q", "c", "phase", "cycle")}
    cycles = []
    k = 0
    while len(rows["T"]) < n_samples:
        duration = float(rng.uniform(lo, hi))
        peak = float(rng.uniform(plo, phi))
        rise = float(rng.uniform(0.35, 0.65))
        cycles.append((duration, peak))
        profile = _cycle_profile(duration, peak, rise, rest_s, dt)
        slope = np.sign(np.diff(np.concatenate([[0.0], profile])))
        for command, direction in zip(profile, slope, strict=True):
            obs, _, _, _, info = rig.step(rig.torques_to_action(np.array([command])))
            rows["t"].append(rig.time_s)
            rows["T"].append(rig.screw_torque())
            rows["fn"].append(obs["tactile_total"].copy())
            rows["ft"].append(obs["tactile_tangential"].copy())
            rows["fs"].append(info["contact_normal_force"].copy())
            rows["q"].append(obs["joint_pos"].copy())
            rows["c"].append(obs["tactile_centroid"].copy())
            rows["phase"].append(direction)
            rows["cycle"].append(k)
            if len(rows["T"]) >= n_samples:
                break
        k += 1
    return ForceDataset(
        time_s=np.array(rows["t"]),
        torque_nm=np.array(rows["T"]),
        normal_n=np.array(rows["fn"]),
        tangential_n=np.array(rows["ft"]),
        solver_normal_n=np.array(rows["fs"]),
        joint_pos=np.array(rows["q"]),
        centroid_tip=np.array(rows["c"]),
        phase=np.array(rows["phase"], dtype=int),
        cycle=np.array(rows["cycle"], dtype=int),
        cycles=cycles,
        meta={
            "seed": seed,
            "sample_hz": sample_hz,
            "object": rig.obj.name,
            "yaw_deg": float(np.degrees(rig.yaw_rad)),
            "tactile": dict(tactile or {}),
            "fingers": rig.hand.finger_names,
        },
    )


@dataclass
class LiftTrial:
    """One lift of section 6: grasp at a hold torque on the base, then the base drops and the weight acts.

    Attributes:
        hold_torque_nm: the screw torque held (N m).
        mass_kg: the object's mass.
        slipped: ground truth -- the object moved more than ``slip_distance_m`` from its held position
            within the window after the base began to drop (or fell).
        release_index: first sample after the base began to drop.
        time_s, torque_nm: (n,) sample times and actuator torque.
        normal_n: (n, n_fingers) pad normal totals (N).
        tangential_n: (n, n_fingers, 3) pads' tangential channel (fingertip frames, N).
        displacement_m: (n,) distance of the object from its position at ``release_index`` (m).
        slip_speed: (n, n_fingers) the solver's sliding speed at each fingertip (m/s).
        slip_distance_m: the displacement that counts as a slip (m).
    """

    hold_torque_nm: float
    mass_kg: float
    slipped: bool
    release_index: int
    time_s: np.ndarray
    torque_nm: np.ndarray
    normal_n: np.ndarray
    tangential_n: np.ndarray
    displacement_m: np.ndarray
    slip_speed: np.ndarray
    slip_distance_m: float = 0.005


def lift_trials(
    n_lifts: int,
    seed: int = 0,
    torque_range_nm: tuple[float, float] = (0.02, 0.07),
    mass_range_kg: tuple[float, float] = (0.1, 0.4),
    sample_hz: float = 50.0,
    ramp_s: float = 0.5,
    release_s: float = 1.0,
    window_s: float = 1.0,
    slip_distance_m: float = 0.005,
    tactile: dict | None = None,
) -> list[LiftTrial]:
    """Seed 001, section 6: lifts of the polyhedral object with random hold torques and masses.

    Each lift ramps the screw torque to a hold torque drawn from ``torque_range_nm`` over ``ramp_s``,
    with the object (mass drawn from ``mass_range_kg``) on its base; at ``release_s`` the base drops 5 cm
    over 0.2 s and the grasp alone carries the weight for ``window_s``.
    """
    if not (isinstance(n_lifts, int | np.integer) and n_lifts >= 1):
        raise ValueError(f"n_lifts={n_lifts!r} must be a positive integer")
    for name, (lo, hi) in (("torque_range_nm", torque_range_nm), ("mass_range_kg", mass_range_kg)):
        if not 0 < lo <= hi:
            raise ValueError(f"{name}={(lo, hi)!r} must be 0 < low <= high")
    frame_skip = 500.0 / float(sample_hz)
    if abs(frame_skip - round(frame_skip)) > 1e-9 or round(frame_skip) < 1:
        raise ValueError(f"sample_hz={sample_hz!r} must divide the 500 Hz physics rate")
    rng = np.random.default_rng(seed)
    rig = PolyhedronRig(frame_skip=int(round(frame_skip)), release_s=release_s, tactile=tactile)
    nominal = rig.object_mass_kg()
    dt = rig.dt
    n_steps = int(round((release_s + 0.2 + window_s) / dt))
    trials = []
    for k in range(n_lifts):
        torque = float(rng.uniform(*torque_range_nm))
        mass = float(rng.uniform(*mass_range_kg))
        obs, _ = rig.reset(seed=int(seed) * 100003 + k)
        rig.set_object_mass_scale(mass / nominal)
        # the constraint solver's inverse weights follow the new mass (a scratch MjData: mj_setConst resets its data)
        mujoco.mj_setConst(rig.model, mujoco.MjData(rig.model))
        rows: dict[str, list] = {k_: [] for k_ in ("t", "T", "fn", "ft", "p", "v")}
        release_index = -1
        for step in range(n_steps):
            command = torque * min(1.0, (step + 1) * dt / ramp_s)
            if release_index < 0 and rig.time_s + dt > release_s + 1e-9:
                release_index = step
            obs, _, _, _, info = rig.step(rig.torques_to_action(np.array([command])))
            rows["t"].append(rig.time_s)
            rows["T"].append(rig.screw_torque())
            rows["fn"].append(obs["tactile_total"].copy())
            rows["ft"].append(obs["tactile_tangential"].copy())
            rows["p"].append(rig.object_pos.copy())
            rows["v"].append(info["slip_speed"].copy())
        pos = np.array(rows["p"])
        held = pos[release_index - 1] if release_index > 0 else pos[0]
        disp = np.linalg.norm(pos - held, axis=1)
        trials.append(
            LiftTrial(
                hold_torque_nm=torque,
                mass_kg=mass,
                slipped=bool(disp[release_index:].max() > slip_distance_m),
                release_index=release_index,
                time_s=np.array(rows["t"]),
                torque_nm=np.array(rows["T"]),
                normal_n=np.array(rows["fn"]),
                tangential_n=np.array(rows["ft"]),
                displacement_m=disp,
                slip_speed=np.array(rows["v"]),
                slip_distance_m=slip_distance_m,
            )
        )
    return trials
