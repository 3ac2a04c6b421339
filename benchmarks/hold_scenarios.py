"""Two HoldForce-v0 scenarios from the seeds, run with the ``hold_qp`` expert (and seed 003's ``robust_grasp``).

``seed003`` -- the liquid-filled bottle (seed 003, section 9.5): the hand lays the bottle's axis
horizontal (a 90 deg tilt over 0.5 s that puts the fingers under the bottle and the thumb above it),
then turns it about its axis through four poses (0, 20, 40, 60 deg, 0.8 s each, each change of pose a 0.4 s
ramp at the start of its dwell: 50 deg/s, as an arm turns the hand -- ``--step-s 0`` jumps, the load's direction
turning 20 deg within a control step) and then continuously back (-20 deg/s); the liquid's centre of mass moves
inside the bottle as it turns. The
expert solves the seed-003 LP (least summed normal force, with a 10 % friction margin) every step
from its tactile contacts, without a grip target: with the LP's forces alone, with ``hold_qp``'s
servo stiffness about its reference, and with that and its object impedance (``SEED003_EXPERTS``).
Reported per pose (late in its dwell):
the summed fingertip normal force the grasp applies, what the expert planned, the LP optimum for
the same instant computed from the simulator's true fingertip contacts and the true
(liquid-shifted) centre of mass, applied / optimum (target within 10 %), applied / planned (the
force tracking of the position servos) and the object's displacement. The turn range stops at
60 deg because beyond it gravity pulls the bottle out along the fingers.

``seed000`` -- the object carried along a 3-D sinusoid for 5 s with no rotation (seed 000, section V)
by the four-finger hand: each finger's three contact-force components over time (its Fig. 4)
saved as a plot, and whether every fingertip force stayed inside its friction cone.

Usage::

    python benchmarks/hold_scenarios.py            # both, 10 seeds each (~30 s)
    python benchmarks/hold_scenarios.py seed003 --seeds 20
    python benchmarks/hold_scenarios.py seed003 --mass-noise 0 --configs robust_grasp lp+stiffness
    python benchmarks/hold_scenarios.py seed003 --step-s 0   # the pose changes as jumps (before 2026-12-23)
    python benchmarks/hold_scenarios.py budget --seeds 30    # robust_grasp's force budget, stage by stage
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

import dexgym  # noqa: F401
from dexgym.experts import make_expert
from dexgym.grasp import (
    ForceOptimizer,
    contact_frames,
    contact_hand_jacobian,
    grasp_matrix,
    grasp_state_from_contacts,
    hand_jacobian,
)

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
        "step_s": 0.4,
        "rate_deg_s": -20.0,
    }
}


#: the LP of each contact count, built once (a CasADi Function per problem structure)
_LP_OPTIMIZERS: dict[tuple[int, int], ForceOptimizer] = {}


def lp_optimum(env: gym.Env) -> float:
    """Least summed fingertip normal force (N) holding the object now (seed 003 LP, true contacts)."""
    u = env.unwrapped
    d, sc = u.data, u.scene
    st = grasp_state_from_contacts(u.contacts, d.subtree_com[sc.object_body].copy(), u.obj.friction, tips_only=True)
    if st.n_contacts < 2:
        return float("nan")
    w = np.zeros(6)
    w[:3] = u.object_mass_kg() * u.model.opt.gravity
    key = (st.n_contacts, u.hand.n_actuators)
    if key not in _LP_OPTIMIZERS:
        _LP_OPTIMIZERS[key] = ForceOptimizer(*key, 8, "lp")
    sol = _LP_OPTIMIZERS[key].solve(st.G, hand_jacobian(sc, d, st), w, u.obj.friction, sc.torque_limits)
    return float(sol.forces[:, 0].sum()) if sol.feasible else float("nan")


#: the expert configurations the seed-003 scenario runs, all solving the LP (a 10 % friction
#: margin, mu_safety 0.9; no grip target, no squeeze) with the fingers that do not touch kept at
#: their set-points (``close_free_fingers`` False: in this turn, fingers closing on dropped the
#: bottle on 4 of 10 seeds with the stiffness): its forces alone (set-points about the current
#: angles), with hold_qp's servo stiffness about the hold's reference, and with that and
#: hold_qp's object impedance
SEED003_EXPERTS = {
    "lp": {"impedance": False, "stiffness_share": 0.0},
    "lp+stiffness": {"impedance": False, "stiffness_share": 0.5},
    "lp+stiffness+impedance": {"impedance": True, "stiffness_share": 0.5},
    # seed 003's scheme (issue 18): the robust grasp synthesised for the turn's gravity set (grasp="robust"), the
    # LP with the uncertainty torque margin and the inner loop on the normal forces (dexgym.experts.robust_grasp)
    # configured for the target, which compares the applied forces with the LP optimum (the defaults are what
    # HoldForce's episodes use): no squeeze beyond the LP's forces (default 3 % of the grip), no transient squeeze
    # after a pose change (the poses ramp: there is no impact to brace for), no cone narrowing for the normals'
    # uncertainty (touch locates them within 1-2 deg here; the seed's torque margin stays), the impedance's
    # reference drifting after the bottle with 0.5 s (it resists a slip, not the settled offset of a moved liquid),
    # and the bottle weighed in the hand for the first 2 s of the hold (mass_noise: the nominal mass is 0.91-1.09 of
    # the true; later pushes are the turn's, not weight). Chosen on seeds 0-29 (2026-12-24), checked on 30-59.
    "robust_grasp": {
        "expert": "robust_grasp",
        "grasp": "robust",
        "options": {
            "regulate_grip": False,
            "squeeze_fraction": 0.0,
            "transient_squeeze": 0.0,
            "normal_uncertainty_rad": 0.0,
            "object_reference_s": 0.5,
            "mass_estimate_s": 2.0,
        },
    },
}


def friction_usage(env: gym.Env) -> float:
    """Largest |f_t| / (mu f_n) over the fingertip contacts now (the simulator's forces; 1: on the cone)."""
    u = env.unwrapped
    cs = u.contacts
    out = 0.0
    for i in np.nonzero(cs.is_tip & (cs.finger >= 0))[0]:
        if cs.force[i, 0] > 1e-6:
            out = max(out, float(np.hypot(cs.force[i, 1], cs.force[i, 2]) / (u.obj.friction * cs.force[i, 0])))
    return out


def seed003_env(grasp: str, mass_noise: float, scenario: dict = SEED003) -> gym.Env:
    """HoldForce-v0 with the liquid-filled bottle turned by ``scenario`` (default :data:`SEED003`)."""
    return gym.make(
        "dexgym/HoldForce-v0", object="bottle", disturbances=scenario, quality_info=False, grasp=grasp,
        mass_noise=mass_noise,
    )  # fmt: skip


def sample_times(env: gym.Env, scenario: dict = SEED003) -> list[float]:
    """When each pose is sampled (s): late in its dwell (the liquid has settled), and at the end of the continuous
    turn."""
    turn, u = scenario["turn"], env.unwrapped
    dwell, tilt_s = turn["dwell_s"], turn["tilt_s"]
    return [tilt_s + (k + 0.9) * dwell for k in range(len(turn["angles_deg"]))] + [u.episode_seconds - 2 * u.dt]


def seed003(
    seeds: int, configs: list[str] | None = None, mass_noise: float = 0.1, step_s: float | None = None
) -> list[dict]:
    """The bottle scenario's rows (see the module docstring); ``step_s`` overrides the pose changes' ramp (s)."""
    scenario = SEED003 if step_s is None else {"turn": {**SEED003["turn"], "step_s": float(step_s)}}
    rows = []
    envs: dict[str, gym.Env] = {}
    for config in configs or list(SEED003_EXPERTS):
        options = SEED003_EXPERTS[config]
        grasp = options.get("grasp", "closing")
        if grasp not in envs:
            envs[grasp] = seed003_env(grasp, mass_noise, scenario)
        env = envs[grasp]
        u = env.unwrapped
        poses = sample_times(env, scenario)
        for seed in range(seeds):
            obs, info = env.reset(seed=seed)
            if options.get("expert", "hold_qp") == "hold_qp":
                expert = make_expert(
                    "hold_qp", env, method="lp", regulate_grip=False, extra_grip_n=0.0, min_normal_n=0.05, mu_safety=0.9
                )
                if not options["impedance"]:
                    expert.hold_stiffness_n_per_m = expert.hold_damping_ns_per_m = 0.0
                expert.stiffness_share = options["stiffness_share"]
                expert.close_free_fingers = False
            else:
                expert = make_expert(options["expert"], env, **options.get("options", {}))
            expert.reset(seed)
            done, k, slips, seed_rows = False, 0, 0, []
            while not done:
                obs, _, term, trunc, info = env.step(expert.act(obs, info))
                done = term or trunc
                slips += int(np.any(info["slip"]))
                if k < len(poses) and u.time_s >= poses[k] - 1e-9:
                    d = expert.diagnostics
                    applied = float(info["contact_normal_force"].sum())
                    planned = d.get("planned_sum_normal_n")
                    if planned is None:
                        planned = float(d.get("mean_normal_force_n", np.nan)) * int(d.get("n_contacts", 0))
                    optimum = lp_optimum(env)
                    label = f"{np.rad2deg(info['turn_angle']):.0f} deg" if k < len(poses) - 1 else "turn end"
                    seed_rows.append(
                        {
                            "expert": config,
                            "seed": seed,
                            "pose": label,
                            "sum_fn_n": applied,
                            "planned_n": planned if planned > 0 else float("nan"),
                            "lp_optimum_n": optimum,
                            "ratio": applied / optimum if optimum > 0 else float("nan"),
                            "tracking": applied / planned if planned > 0 else float("nan"),
                            "displacement_mm": 1000 * float(info["object_displacement"]),
                            "friction_usage": friction_usage(env),
                        }
                    )
                    k += 1
            for r in seed_rows:
                r.update(
                    dropped=bool(info["dropped"]), slip_steps=slips, max_displacement_mm=1000 * info["max_displacement"]
                )
            rows += seed_rows
            if info["dropped"]:  # the poses it never reached count as missed
                rows += [{"expert": config, "seed": seed, "pose": "(dropped)", "ratio": float("nan"), "dropped": True}]
    return rows


def seed003_summary(rows: list[dict]) -> list[dict]:
    """Per expert configuration: poses within 10 % of the LP optimum, force tracking, drops, slide, cones."""
    out = []
    for config in SEED003_EXPERTS:
        mine = [r for r in rows if r["expert"] == config]
        if not mine:
            continue
        sampled = [r for r in mine if r["pose"] != "(dropped)"]
        seeds = sorted({r["seed"] for r in mine})
        n_poses = len(SEED003["turn"]["angles_deg"]) + 1
        ratios = np.array([r["ratio"] for r in sampled], dtype=float)
        tracking = np.array([r["tracking"] for r in sampled], dtype=float)
        within = int(np.sum(np.abs(ratios - 1.0) <= 0.10))
        out.append(
            {
                "expert": config,
                "runs": len(seeds),
                "dropped": len({r["seed"] for r in mine if r.get("dropped")}),
                "poses_within_10pct": f"{within}/{n_poses * len(seeds)}",
                "median_ratio": float(np.nanmedian(ratios)) if np.isfinite(ratios).any() else float("nan"),
                "median_tracking": float(np.nanmedian(tracking)) if np.isfinite(tracking).any() else float("nan"),
                "max_displacement_mm": max((r.get("max_displacement_mm", 0.0) for r in sampled), default=float("nan")),
                "max_friction_usage": max((r.get("friction_usage", 0.0) for r in sampled), default=float("nan")),
                "slip_steps_median": float(np.median([r.get("slip_steps", 0) for r in sampled])) if sampled else 0.0,
            }
        )
    return out


#: the force budget's stages, each the one before plus one more thing the expert does not know or does
BUDGET_STAGES = {
    "located": "LP on the contacts as touch located them (true mass and centre of mass)",
    "nominal_mass": "+ the nominal mass and the observed centre (the expert's load)",
    "restoring": "+ the impedance's restoring force",
    "expert_lp": "the expert's LP (+ torque margin, cones, finger gravity)",
    "planned": "the plan (+ squeeze and release floor)",
    "applied": "applied (+ the inner loop's tracking)",
}


def _lp_sum(env: gym.Env, G: np.ndarray, J: np.ndarray, w: np.ndarray) -> float:
    """Least summed normal force (N) of the LP on given grasp and hand Jacobians (the optimum's LP: mu, 8 edges)."""
    u = env.unwrapped
    key = (G.shape[1] // 3, u.hand.n_actuators)
    if key not in _LP_OPTIMIZERS:
        _LP_OPTIMIZERS[key] = ForceOptimizer(*key, 8, "lp")
    sol = _LP_OPTIMIZERS[key].solve(G, J, w, u.obj.friction, u.scene.torque_limits)
    return float(sol.forces[:, 0].sum()) if sol.feasible else float("nan")


def force_budget(seeds: int, mass_noise: float = 0.1) -> list[dict]:
    """Where ``robust_grasp``'s applied force departs from the LP optimum (diagnostic, ``budget`` scenario).

    At each sampled pose of the seed-003 run: the LP optimum, then the LP re-solved stage by stage towards what
    the expert really does (:data:`BUDGET_STAGES`), each as a ratio to the optimum.
    """
    options = SEED003_EXPERTS["robust_grasp"]
    env = seed003_env(options["grasp"], mass_noise)
    u = env.unwrapped
    poses = sample_times(env)
    rows = []
    for seed in range(seeds):
        obs, info = env.reset(seed=seed)
        expert = make_expert(options["expert"], env, **options["options"])
        expert.reset(seed)
        done, k = False, 0
        while not done:
            obs, _, term, trunc, info = env.step(expert.act(obs, info))
            done = term or trunc
            plan = expert.last_plan_inputs
            if k >= len(poses) or u.time_s < poses[k] - 1e-9 or plan is None:
                continue
            k += 1
            optimum = lp_optimum(env)
            tc, d = plan.contacts, expert.diagnostics
            frames = contact_frames(tc.normals)
            jacp, _ = expert.kin.fingertip_jacobians(plan.joint_pos, expert.palm_pose, expert._points_per_finger(tc))
            J = contact_hand_jacobian(jacp[tc.fingers], frames, coupling=expert.C)
            com = u.data.subtree_com[u.scene.object_body].copy()
            w_true, w_nominal = np.zeros(6), np.zeros(6)
            w_true[:3] = u.object_mass_kg() * u.model.opt.gravity
            w_nominal[:3] = expert.mass_nominal * expert.gravity_now()
            G_obs = grasp_matrix(tc.points, frames, plan.centre)
            stages = {
                "located": _lp_sum(env, grasp_matrix(tc.points, frames, com), J, w_true),
                "nominal_mass": _lp_sum(env, G_obs, J, w_nominal),
                "restoring": _lp_sum(env, G_obs, J, w_nominal + np.r_[plan.restoring_force_n, 0, 0, 0]),
                "expert_lp": float(d.get("lp_sum_normal_n", np.nan)),
                "planned": float(d.get("planned_sum_normal_n", np.nan)),
                "applied": float(info["contact_normal_force"].sum()),
            }
            rows.append(
                {"seed": seed, "pose": k - 1, "mass_ratio": u.object_mass_kg() / expert.mass_nominal}
                | {name: value / optimum for name, value in stages.items()}
            )
    return rows


def force_budget_summary(rows: list[dict]) -> list[dict]:
    """Per stage: samples within 10 % of the optimum and the median ratio."""
    out = []
    for name, what in BUDGET_STAGES.items():
        v = np.array([r[name] for r in rows], dtype=float)
        out.append(
            {
                "stage": name,
                "what": what,
                "within_10pct": f"{int(np.sum(np.abs(v - 1.0) <= 0.10))}/{len(v)}",
                "median_ratio": float(np.nanmedian(v)) if np.isfinite(v).any() else float("nan"),
            }
        )
    return out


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
    parser.add_argument(
        "which", nargs="*",
        help="seed003 and/or seed000 (default both); budget: robust_grasp's force budget in seed003 (diagnostic)",
    )  # fmt: skip
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument(
        "--configs", nargs="+", default=None, help=f"seed003 configurations (default all: {list(SEED003_EXPERTS)})"
    )
    parser.add_argument(
        "--mass-noise", type=float, default=0.1, help="HoldForce-v0's mass_noise for seed003 (default its own)"
    )
    parser.add_argument(
        "--step-s", type=float, default=SEED003["turn"]["step_s"],
        help="seed003: each change of pose ramps over this time (s); 0 jumps",
    )  # fmt: skip
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error(f"--seeds {args.seeds} must be at least 1")
    args.which = args.which or ["seed003", "seed000"]
    bad = set(args.which) - {"seed003", "seed000", "budget"}
    if bad:
        parser.error(f"unknown scenario(s) {sorted(bad)}; expected some of seed003, seed000, budget")
    out_dir = RESULTS_DIR / "hold_scenarios"
    payload = {}
    if "seed003" in args.which:
        bad_cfg = set(args.configs or []) - set(SEED003_EXPERTS)
        if bad_cfg:
            parser.error(f"unknown configuration(s) {sorted(bad_cfg)}; expected some of {list(SEED003_EXPERTS)}")
        if args.step_s < 0:
            parser.error(f"--step-s {args.step_s} must be >= 0")
        rows = seed003(args.seeds, args.configs, args.mass_noise, args.step_s)
        cols = [
            "expert",
            "seed",
            "pose",
            "sum_fn_n",
            "planned_n",
            "lp_optimum_n",
            "ratio",
            "tracking",
            "displacement_mm",
            "friction_usage",
        ]
        print(format_table([r for r in rows if r["pose"] != "(dropped)"], cols))
        summary = seed003_summary(rows)
        print(format_table(summary, list(summary[0])))
        key = "seed003" if args.mass_noise == 0.1 else f"seed003_mass_noise_{args.mass_noise:g}"
        if args.step_s != SEED003["turn"]["step_s"]:
            key += f"_step_{args.step_s:g}"
        if args.seeds != 10 or args.configs:  # a partial or larger run beside the standard one
            key += f"_{args.seeds}_seeds" + ("_" + "_".join(args.configs) if args.configs else "")
        payload[key] = {
            "rows": rows,
            "summary": summary,
            "mass_noise": args.mass_noise,
            "step_s": args.step_s,
            "seeds": args.seeds,
        }
    if "budget" in args.which:
        rows = force_budget(args.seeds, args.mass_noise)
        summary = force_budget_summary(rows)
        print(format_table(summary, list(summary[0])))
        key = "budget" if args.mass_noise == 0.1 else f"budget_mass_noise_{args.mass_noise:g}"
        payload[key] = {"rows": rows, "summary": summary, "mass_noise": args.mass_noise, "seeds": args.seeds}
    if "seed000" in args.which:
        rows = seed000(args.seeds, out_dir)
        print(format_table(rows, ["seed", "success", "dropped", "forces_inside_cones", "max_displacement_mm"]))
        print(f"plot: {out_dir / 'seed000_forces.png'}")
        payload["seed000"] = {"rows": rows}
    path = RESULTS_DIR / "hold_scenarios.json"
    if path.exists():  # keep the scenarios this run does not redo
        previous = json.loads(path.read_text())
        payload = {k: v for k, v in previous.items() if k != "machine"} | payload
    print(f"wrote {write_json('hold_scenarios', payload)}")


if __name__ == "__main__":
    main()
