"""Two HoldForce-v0 scenarios from the seeds, run with the ``hold_qp`` expert.

``seed003`` -- the liquid-filled bottle (seed 003, section 9.5): the hand lays the bottle's axis
horizontal (a 90 deg tilt over 0.5 s, palm up), then turns it about its axis through four poses
(0, 20, 40, 60 deg, 0.8 s each) and then continuously back (-20 deg/s); the liquid's centre of
mass moves inside the bottle as it turns. The expert solves the seed-003 LP (least summed normal
force) every step, without a grip target. Reported per pose: the summed normal force the grasp
applies, the LP optimum for the same instant computed from the simulator's true contacts and the
true (liquid-shifted) centre of mass, their ratio (target within 10 %), and slip. The turn range
stops at 60 deg because beyond it gravity pulls the bottle out along the fingers.

``seed000`` -- the object carried along a 3-D sinusoid for 5 s with no rotation (seed 000, section V)
by the four-finger hand: each finger's three contact-force components over time (its Fig. 4)
saved as a plot, and whether every fingertip force stayed inside its friction cone.

Usage::

    python benchmarks/hold_scenarios.py            # both, 5 seeds each (~1 min)
    python benchmarks/hold_scenarios.py seed003 --seeds 10
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401
from dexgym.experts import make_expert
from dexgym.grasp import ForceOptimizer, grasp_state_from_contacts, hand_jacobian

try:
    from benchmarks._common import RESULTS_DIR, format_table, write_json
except ImportError:  # pragma: no cover
    from _common import RESULTS_DIR, format_table, write_json

SEED003 = {
    "turn": {
        "axis_palm": (0.0, 1.0, 0.0),  # the bottle's axis
        "tilt_axis_palm": (0.0, 0.0, 1.0),
        "tilt_deg": -90.0,  # lays the axis horizontal, palm up
        "tilt_s": 0.5,
        "angles_deg": (0.0, 20.0, 40.0, 60.0),
        "dwell_s": 0.8,
        "rate_deg_s": -20.0,
    }
}


def lp_optimum(env: gym.Env) -> float:
    """Least summed fingertip normal force (N) holding the object now (seed 003 LP, true contacts)."""
    u = env.unwrapped
    d, sc = u.data, u.scene
    st = grasp_state_from_contacts(u.contacts, d.subtree_com[sc.object_body].copy(), u.obj.friction, tips_only=True)
    if st.n_contacts < 2:
        return float("nan")
    w = np.zeros(6)
    w[:3] = u.object_mass_kg() * u.model.opt.gravity
    sol = ForceOptimizer(st.n_contacts, u.hand.n_actuators, 8, "lp").solve(
        st.G, hand_jacobian(sc, d, st), w, u.obj.friction, sc.torque_limits
    )
    return float(sol.forces[:, 0].sum()) if sol.feasible else float("nan")


def seed003(seeds: int) -> list[dict]:
    rows = []
    env = gym.make("dexgym/HoldForce-v0", object="bottle", disturbances=SEED003)
    u = env.unwrapped
    dwell = SEED003["turn"]["dwell_s"]
    tilt_s = SEED003["turn"]["tilt_s"]
    poses = [tilt_s + (k + 1) * dwell - u.dt for k in range(4)] + [u.episode_seconds - u.dt]
    for seed in range(seeds):
        expert = make_expert("hold_qp", env, method="lp", regulate_grip=False, extra_grip_n=0.0, min_normal_n=0.05)
        expert.hold_stiffness_n_per_m = expert.hold_damping_ns_per_m = 0.0  # no object impedance: pure LP forces
        obs, info = env.reset(seed=seed)
        expert.reset(seed)
        done, k, slips, max_disp = False, 0, 0, 0.0
        while not done:
            obs, _, term, trunc, info = env.step(expert.act(obs, info))
            done = term or trunc
            slips += int(np.any(info["slip"]))
            max_disp = max(max_disp, info["object_displacement"])
            if k < len(poses) and u.time_s >= poses[k] - 1e-9:
                applied = float(info["contact_normal_force"].sum())
                optimum = lp_optimum(env)
                label = f"{np.rad2deg(info['turn_angle']):.0f} deg" if k < 4 else "continuous end"
                rows.append(
                    {
                        "seed": seed,
                        "pose": label,
                        "sum_fn_n": applied,
                        "lp_optimum_n": optimum,
                        "ratio": applied / optimum if optimum > 0 else float("nan"),
                        "liquid_com_shift_mm": 1000 * float(np.linalg.norm(
                            u.data.subtree_com[u.scene.object_body] - u.data.xpos[u.scene.object_body]
                        )),
                    }
                )  # fmt: skip
                k += 1
        for r in rows:
            if r["seed"] == seed:
                r.update(dropped=bool(info["dropped"]), slip_steps=slips, max_displacement_mm=1000 * max_disp)
    return rows


def seed000(seeds: int, out_dir: Path) -> list[dict]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    carry = {"carry": {"amplitude_m": (0.03, 0.03), "frequency_hz": (0.4, 0.4)}}
    env = gym.make("dexgym/HoldForce-v0", hand="four_finger", object="cylinder", disturbances=carry)
    u = env.unwrapped
    rows = []
    for seed in range(seeds):
        expert = make_expert("hold_qp", env)
        obs, info = env.reset(seed=seed)
        expert.reset(seed)
        n_f = u.scene.n_fingers
        trace = []
        inside, done = True, False
        while not done:
            obs, _, term, trunc, info = env.step(expert.act(obs, info))
            done = term or trunc
            cs = u.contacts
            f = np.zeros((n_f, 3))
            for i in np.nonzero(cs.is_tip & (cs.finger >= 0))[0]:
                f[cs.finger[i]] += cs.force[i]
                inside &= bool(np.hypot(cs.force[i, 1], cs.force[i, 2]) <= u.obj.friction * cs.force[i, 0] + 1e-6)
            trace.append((u.time_s, f))
        t = np.array([x[0] for x in trace])
        forces = np.stack([x[1] for x in trace])
        rows.append(
            {
                "seed": seed,
                "success": bool(info["is_success"]),
                "dropped": bool(info["dropped"]),
                "forces_inside_cones": inside,
                "max_displacement_mm": 1000 * info["max_displacement"],
                "mean_grip_n": float(0.5 * forces[:, :, 0].sum(axis=1).mean()),
            }
        )
        if seed == 0:
            fig, axes = plt.subplots(1, n_f, figsize=(4 * n_f, 3), sharey=True)
            for k, ax in enumerate(axes):
                for c, label in enumerate(("normal", "tangent 1", "tangent 2")):
                    ax.plot(t, forces[:, k, c], label=label)
                ax.set_title(u.hand.finger_names[k])
                ax.set_xlabel("time (s)")
            axes[0].set_ylabel("contact force on the object (N)")
            axes[0].legend()
            fig.suptitle("four_finger hand carrying the cylinder along a 3-D sinusoid (seed 000, Fig. 4)")
            fig.tight_layout()
            out_dir.mkdir(parents=True, exist_ok=True)
            fig.savefig(out_dir / "seed000_forces.png", dpi=110)
            plt.close(fig)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("which", nargs="*", help="seed003 and/or seed000 (default both)")
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    args.which = args.which or ["seed003", "seed000"]
    bad = set(args.which) - {"seed003", "seed000"}
    if bad:
        parser.error(f"unknown scenario(s) {sorted(bad)}; expected seed003 and/or seed000")
    out_dir = RESULTS_DIR / "hold_scenarios"
    payload = {}
    if "seed003" in args.which:
        rows = seed003(args.seeds)
        print(format_table(rows, ["seed", "pose", "sum_fn_n", "lp_optimum_n", "ratio", "liquid_com_shift_mm"]))
        ratios = np.array([r["ratio"] for r in rows], dtype=float)
        within = float(np.mean(np.abs(ratios - 1.0) <= 0.10))
        dropped = sorted({r["seed"] for r in rows if r["dropped"]})
        print(f"poses within 10 % of the LP optimum: {within:.2f}; dropped runs {len(dropped)} (seeds {dropped})")
        payload["seed003"] = {"rows": rows, "share_within_10pct": within}
    if "seed000" in args.which:
        rows = seed000(args.seeds, out_dir)
        print(format_table(rows, ["seed", "success", "dropped", "forces_inside_cones", "max_displacement_mm"]))
        print(f"plot: {out_dir / 'seed000_forces.png'}")
        payload["seed000"] = {"rows": rows}
    print(f"wrote {write_json('hold_scenarios', payload)}")


if __name__ == "__main__":
    main()
