"""How fast does a held object creep under MuJoCo's soft friction, and does the no-slip pass stop it?

A cylinder (0.15 kg, mu = 0.3, condim 3) is squeezed between two sphere pads (radius 1 cm) with a
normal force ``N`` per pad, and loaded tangentially by gravity, scaled so that each pad carries
``f_t = r mu N`` (``r``: the friction usage, ``|f_t| / (mu f_n)``, below 1 everywhere: real static
friction would hold the object still). The solver options are dexgym's scene's
(:func:`dexgym.scene.set_solver_options`: implicitfast, elliptic cones, impratio 10); the pads are
pressed by force motors. After 0.5 s of squeezing without load, the object's mean sliding speed over
the next 2 s is reported, with ``noslip_iterations`` 0 and that of
:data:`dexgym.scene.NOSLIP_ITERATIONS`, and the creep per newton of tangential force. Second table:
what the pass costs, a bare ``mj_step`` from the same settled HoldForce-v0 grasp with and without it
(interleaved repeats, medians).

Usage::

    python benchmarks/friction_creep.py            # table + benchmarks/results/friction_creep.json
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import dexgym  # noqa: F401  (registers the envs)
from dexgym.scene import NOSLIP_ITERATIONS, TIMESTEP_S, set_solver_options

try:
    from benchmarks._common import write_json
except ImportError:  # run as a script from benchmarks/
    from _common import write_json

MU = 0.3
MASS_KG = 0.15


def creep_speed_mm_s(normal_n: float, usage: float, noslip: bool) -> float:
    """Mean sliding speed (mm/s) of the held cylinder over 2 s (see the module docstring)."""
    spec = mujoco.MjSpec()
    set_solver_options(spec.option, TIMESTEP_S, noslip)
    world = spec.worldbody
    body = world.add_body(name="object", pos=[0.0, 0.0, 0.3])
    body.add_freejoint()
    friction = [MU, 0.005, 0.0001]
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.05, 0], mass=MASS_KG, friction=friction, condim=3)
    for side in (-1, 1):
        pad = world.add_body(name=f"pad{side}", pos=[side * 0.045, 0.0, 0.3])
        pad.add_joint(name=f"slide{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-side, 0.0, 0.0], damping=0.5)
        pad.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], mass=0.02, friction=friction, condim=3)
        act = spec.add_actuator(name=f"press{side}", target=f"slide{side}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gainprm[0] = 1.0
    model = spec.compile()
    data = mujoco.MjData(model)
    data.ctrl[:] = normal_n
    model.opt.gravity[:] = 0.0
    for _ in range(int(0.5 / TIMESTEP_S)):
        mujoco.mj_step(model, data)
    # per pad f_t = m g / 2 = usage * mu * N
    model.opt.gravity[:] = [0.0, 0.0, -2.0 * usage * MU * normal_n / MASS_KG]
    z0 = float(data.qpos[2])
    steps = int(2.0 / TIMESTEP_S)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return (z0 - float(data.qpos[2])) / (steps * TIMESTEP_S) * 1000.0


def step_cost_us(hand: str, repeats: int = 7, steps: int = 1000) -> dict:
    """Median bare ``mj_step`` time (us) from a settled HoldForce-v0 grasp, without and with the pass."""
    envs = {
        ns: gym.make("dexgym/HoldForce-v0", hand=hand, quality_info=False, noslip=ns).unwrapped for ns in (False, True)
    }
    times: dict[bool, list[float]] = {False: [], True: []}
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    for u in envs.values():
        u.reset(seed=0)
    for _ in range(repeats):
        for ns, u in envs.items():
            state = np.empty(mujoco.mj_stateSize(u.model, spec))
            mujoco.mj_getState(u.model, u.data, state, spec)
            t0 = time.perf_counter()
            for _ in range(steps):
                mujoco.mj_step(u.model, u.data)
            times[ns].append((time.perf_counter() - t0) / steps * 1e6)
            mujoco.mj_setState(u.model, u.data, state, spec)
    soft, noslip = float(np.median(times[False])), float(np.median(times[True]))
    return {"hand": hand, "mj_step_us_soft": soft, "mj_step_us_noslip": noslip, "ratio": noslip / soft}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--normal", type=float, nargs="+", default=[2.0, 5.0], help="normal force per pad (N)")
    parser.add_argument("--usage", type=float, nargs="+", default=[0.3, 0.5, 0.7, 0.9], help="|f_t| / (mu f_n)")
    args = parser.parse_args()
    for name, values in (("--normal", args.normal), ("--usage", args.usage)):
        bad = [v for v in values if not v > 0]
        if bad:
            raise SystemExit(f"{name} {bad} must be positive")
    rows = []
    for noslip in (False, True):
        for normal in args.normal:
            speeds = [creep_speed_mm_s(normal, r, noslip) for r in args.usage]
            per_newton = [v / (r * MU * normal) for v, r in zip(speeds, args.usage, strict=True)]
            iterations = NOSLIP_ITERATIONS if noslip else 0
            rows.append(
                {
                    "noslip_iterations": iterations,
                    "normal_n": normal,
                    "creep_mm_s": speeds,
                    "creep_mm_s_per_n": per_newton,
                }
            )
    head = " | ".join(f"r = {r:g}" for r in args.usage)
    print(f"| noslip_iterations | f_n (N) | creep (mm/s) at {head} | creep per newton of f_t (mm/s/N) |")
    print("|---|---|" + "---|" * len(args.usage) + "---|")
    for row in rows:
        cells = " | ".join(f"{abs(v):.3f}" for v in row["creep_mm_s"])
        lo, hi = (abs(v) for v in (min(row["creep_mm_s_per_n"]), max(row["creep_mm_s_per_n"])))
        spread = f"{lo:.2f}" if abs(hi - lo) < 5e-3 else f"{lo:.2f} to {hi:.2f}"
        print(f"| {row['noslip_iterations']} | {row['normal_n']:g} | {cells} | {spread} |")
    costs = [step_cost_us(hand) for hand in ("dlr_hit2", "four_finger")]
    print("\n| hand (settled HoldForce-v0 grasp) | mj_step without the pass (us) | with it (us) | ratio |")
    print("|---|---|---|---|")
    for c in costs:
        print(f"| {c['hand']} | {c['mj_step_us_soft']:.1f} | {c['mj_step_us_noslip']:.1f} | {c['ratio']:.2f} |")
    write_json(
        "friction_creep",
        {"usage": args.usage, "mu": MU, "timestep_s": TIMESTEP_S, "rows": rows, "step_cost": costs},
    )


if __name__ == "__main__":
    main()
