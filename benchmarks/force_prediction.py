"""Seed 001 on ``tendon3``: grasp-force prediction from the actuator torque, and slip detection.

What it measures (``python benchmarks/force_prediction.py``, ~1 min on 2 cores):

1. the squeeze-and-release experiment (section 5.2): 2599 samples of cycles of different durations on
   the polyhedral object standing on its base (:func:`dexgym.tendon.experiment.squeeze_release_cycles`);
2. the 1-15-3 tansig network trained by Levenberg-Marquardt on a random 70/15/15 division with
   validation stopping (:func:`dexgym.tendon.network.train_levenberg_marquardt`): MSE and regression R
   per output on the test part (the paper: MSE 2e-2, the R plots of its fig. 7), training time; the
   same with MINPACK's LM (``scipy.optimize.least_squares(method="lm")``, no early stopping) from the
   same initial weights as a cross-check; and the network trained on all cycles but two, tested on
   those two (generalisation to unseen cycles, which a random division of a time series does not test);
3. the analytic model (eq. 6, :class:`dexgym.tendon.TendonStatics`) on the same test samples, with the
   joint angles and the pads' contact centroids: friction neglected, and with its sign from the
   squeeze/release phase;
4. slip detection (section 6) on lifts with random hold torques and masses: the threshold calibrated
   on 100 lifts, the true and false positive rates on 100 held-out lifts.

Everything twice: with the simulated pads as they are (noise-free) and with sensor noise (0.02 N per
taxel, about 0.08 N on a pad's total -- a FlexiForce-like repeatability of ~1 % of a 10 N range).

Writes ``benchmarks/results/force_prediction.json`` and the figures under
``benchmarks/results/force_prediction/`` (regression, fit, training performance, prediction, slip).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense products: BLAS threads only contend here
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, format_table, write_json  # noqa: E402

from dexgym.hands import make_hand  # noqa: E402
from dexgym.kinematics import HandKinematics  # noqa: E402
from dexgym.tendon import TendonStatics  # noqa: E402
from dexgym.tendon.experiment import PolyhedronRig, lift_trials, squeeze_release_cycles  # noqa: E402
from dexgym.tendon.network import ForceNet, MinMax, regression_r, train_levenberg_marquardt  # noqa: E402
from dexgym.tendon.slip import SlipDetector, calibrate_threshold, detection_rates  # noqa: E402

PAPER = {"mse": 2e-2, "n_samples": 2599, "architecture": "1-15-3 tansig, trainlm, 70/15/15"}
NOISY = {"noise_std_n": 0.02}
CONTACT_THRESHOLD_N = 0.05


def analytic_predictions(ds, rig: PolyhedronRig, friction: str) -> np.ndarray:
    """Eq. 6 at every sample: normal forces from T, the joint angles and the pads' centroids (clipped at 0)."""
    hand = rig.hand
    statics = TendonStatics(hand, rig.palm_pose, rig.model.opt.gravity.copy())
    kin = HandKinematics(hand)
    pad = np.array([np.asarray(f.pad.normal_tip) * f.tip_radius_m for f in hand.fingers])
    out = np.zeros_like(ds.normal_n)
    for k in range(len(ds)):
        q = ds.joint_pos[k]
        touching = ds.normal_n[k] > CONTACT_THRESHOLD_N
        local = np.where(touching[:, None], ds.centroid_tip[k], pad)
        poses = kin.fingertip_poses(q, rig.palm_pose)
        offsets = np.einsum("nij,nj->ni", poses[:, :3, :3], local)
        sign = float(ds.phase[k]) if friction == "phase" else 0.0
        f = statics.contact_forces(ds.torque_nm[k], q, poses[:, :3, 3] + offsets, offsets, friction_sign=sign)
        out[k] = np.maximum(f.normal, 0.0)  # a contact only pushes
    return out


def metrics(pred: np.ndarray, target: np.ndarray) -> dict:
    err = pred - target
    return {
        "mse": float(np.mean(err**2)),
        "mse_per_output": np.mean(err**2, axis=0).tolist(),
        "rmse_n": float(np.sqrt(np.mean(err**2))),
        "r_per_output": regression_r(pred, target).tolist(),
    }


def scipy_lm(x: np.ndarray, y: np.ndarray, split: dict, seed: int, max_nfev: int = 400) -> tuple[ForceNet, float, int]:
    """MINPACK's Levenberg-Marquardt on the training part, from the same Nguyen-Widrow weights."""
    from scipy.optimize import least_squares

    net = ForceNet(1, 15, y.shape[1])
    tr = split["train"]
    net.x_map, net.y_map = MinMax.fit(x[tr, None]), MinMax.fit(y[tr])
    rng = np.random.default_rng(seed)
    rng.permutation(len(x))  # the same draws as train_levenberg_marquardt (division, then weights)
    net.init_nguyen_widrow(rng)
    xn, yn = net.x_map.forward(x[tr, None]), net.y_map.forward(y[tr])
    t0 = time.perf_counter()
    sol = least_squares(
        lambda w: net.residuals(w, xn, yn), net.w, jac=lambda w: net.jacobian(w, xn), method="lm", max_nfev=max_nfev
    )
    net.w = sol.x
    return net, time.perf_counter() - t0, int(sol.nfev)


def plot_all(out_dir: Path, ds, res, pred_all: np.ndarray, names: list[str], slip_trial, detector, kappa) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    # fig. 7: regression (outputs vs targets) on training, validation, test and all samples
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.4))
    colours = ["tab:blue", "tab:green", "tab:red"]
    for ax, part in zip(axes, ("train", "val", "test", "all"), strict=True):
        idx = np.arange(len(ds)) if part == "all" else res.split[part]
        t, p = ds.normal_n[idx], pred_all[idx]
        r = regression_r(p, t)
        lim = [0.0, max(t.max(), p.max()) * 1.05]
        for i, name in enumerate(names):
            ax.scatter(t[:, i], p[:, i], s=4, alpha=0.5, color=colours[i], label=f"{name}: R={r[i]:.5f}")
        ax.plot(lim, lim, "k--", lw=0.8)
        ax.set(title={"train": "Training", "val": "Validation", "test": "Test", "all": "All"}[part])
        ax.set(xlabel="target (pad normal force, N)", ylabel="output (network, N)", xlim=lim, ylim=lim)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    files.append(str(out_dir / "regression.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    # fig. 8: function fit -- targets and outputs against the input torque
    fig, ax = plt.subplots(figsize=(7, 5))
    grid = np.linspace(0.0, ds.torque_nm.max(), 400)
    curve = res.net.predict(grid)
    for i, name in enumerate(names):
        ax.scatter(ds.torque_nm, ds.normal_n[:, i], s=3, alpha=0.3, color=colours[i], label=f"{name} targets")
        ax.plot(grid, curve[:, i], color="k", lw=1.0)
    ax.plot([], [], color="k", lw=1.0, label="network output")
    ax.set(xlabel="actuator torque T (N m)", ylabel="fingertip normal force (N)", title="Function fit (1-15-3)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(str(out_dir / "fit.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    # fig. 6: training performance
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for part, c in (("train", "tab:blue"), ("val", "tab:green"), ("test", "tab:red")):
        ax.semilogy(np.arange(1, len(res.history[part]) + 1), res.history[part], color=c, label=part)
    ax.axvline(res.best_epoch, color="k", ls=":", label=f"best validation (epoch {res.best_epoch})")
    ax.set(xlabel="epoch", ylabel="MSE (N^2)", title=f"Levenberg-Marquardt training ({res.stop_reason} stop)")
    ax.legend()
    fig.tight_layout()
    files.append(str(out_dir / "performance.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    # fig. 9: predicted against measured forces over time
    fig, ax = plt.subplots(figsize=(12, 4))
    for i, name in enumerate(names):
        ax.plot(ds.time_s, ds.normal_n[:, i], color=colours[i], lw=1.2, label=f"{name} measured")
        ax.plot(ds.time_s, pred_all[:, i], "k:", lw=1.0)
    ax.plot([], [], "k:", label="network")
    ax.set(xlabel="time (s)", ylabel="normal force (N)", title="Squeeze-and-release cycles: measured and predicted")
    ax.legend(fontsize=8, ncol=4)
    fig.tight_layout()
    files.append(str(out_dir / "prediction.png"))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    # slip: utilisation of one slipping lift
    if slip_trial is not None:
        fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        t = slip_trial.time_s
        u = detector.utilisation(slip_trial.torque_nm, slip_trial.tangential_n)
        ax[0].plot(t, u, label="u = sum |f_t| / (mu sum F_n,pred)")
        ax[0].axhline(kappa, color="r", ls="--", label=f"kappa = {kappa:.3f}")
        k = detector.first_alarm(slip_trial, kappa)
        if k >= 0:
            ax[0].axvline(t[k], color="k", ls=":", label="alarm")
            ax[1].axvline(t[k], color="k", ls=":")
        ax[0].axvline(t[slip_trial.release_index], color="grey", lw=0.8)
        ax[0].set(ylabel="friction utilisation", ylim=(0, 1.5))
        ax[0].legend(fontsize=8)
        ax[1].plot(t, 1000 * slip_trial.displacement_m)
        ax[1].set(xlabel="time (s)", ylabel="object displacement (mm)", ylim=(0, 20))
        fig.suptitle(f"Slip detection: hold {slip_trial.hold_torque_nm:.3f} N m, mass {slip_trial.mass_kg:.2f} kg")
        fig.tight_layout()
        files.append(str(out_dir / "slip.png"))
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def run(variant: str, tactile: dict | None, seed: int, n_lifts: int, plots: bool) -> dict:
    t0 = time.perf_counter()
    ds = squeeze_release_cycles(n_samples=PAPER["n_samples"], seed=seed, tactile=tactile)
    t_data = time.perf_counter() - t0
    names = ds.meta["fingers"]
    res = train_levenberg_marquardt(ds.torque_nm, ds.normal_n, seed=seed)
    te = res.split["test"]
    pred_all = res.net.predict(ds.torque_nm)
    net_test = metrics(pred_all[te], ds.normal_n[te])
    parts = {p: metrics(pred_all[res.split[p]], ds.normal_n[res.split[p]]) for p in ("train", "val")}
    net_lm, t_lm, nfev = scipy_lm(ds.torque_nm, ds.normal_n, res.split, seed)
    scipy_test = metrics(net_lm.predict(ds.torque_nm[te]), ds.normal_n[te])
    # unseen cycles: train on all cycles but the last two, test on those
    last = np.isin(ds.cycle, np.unique(ds.cycle)[-2:])
    rng = np.random.default_rng(seed)
    rest = rng.permutation(np.nonzero(~last)[0])
    n_val = int(round(0.15 / 0.85 * len(rest)))
    held = {"train": np.sort(rest[n_val:]), "val": np.sort(rest[:n_val]), "test": np.nonzero(last)[0]}
    res_cycles = train_levenberg_marquardt(ds.torque_nm, ds.normal_n, seed=seed, split=held)
    cycles_test = metrics(res_cycles.net.predict(ds.torque_nm[held["test"]]), ds.normal_n[held["test"]])
    rig = PolyhedronRig(tactile=tactile, frame_skip=10)
    sub = ds.subset(te)
    analytic = {f: metrics(analytic_predictions(sub, rig, f), sub.normal_n) for f in ("none", "phase")}
    # slip detection on lifts
    t1 = time.perf_counter()
    cal = lift_trials(n_lifts, seed=seed + 11, sample_hz=100, tactile=tactile)
    test = lift_trials(n_lifts, seed=seed + 12, sample_hz=100, tactile=tactile)
    t_lifts = time.perf_counter() - t1
    mu = float(rig.obj.friction)
    detector = SlipDetector(res.net.predict, mu=mu)
    kappa, cal_rates = calibrate_threshold(detector, cal)
    test_rates = detection_rates(detector, test, kappa)
    figures = []
    if plots:
        example = next((t for t in test if t.slipped and detector.first_alarm(t, kappa) >= 0), None)
        out = RESULTS_DIR / "force_prediction" / variant
        root = Path(__file__).resolve().parent.parent
        figures = [
            str(Path(f).relative_to(root)) for f in plot_all(out, ds, res, pred_all, names, example, detector, kappa)
        ]
    return {
        "variant": variant,
        "tactile": dict(tactile or {}),
        "dataset": {
            "n_samples": len(ds),
            "cycles": [{"duration_s": d, "peak_torque_nm": p} for d, p in ds.cycles],
            "torque_range_nm": [float(ds.torque_nm.min()), float(ds.torque_nm.max())],
            "force_max_n": ds.normal_n.max(axis=0).tolist(),
            "fingers": names,
            "collection_time_s": t_data,
            "pad_vs_solver_max_abs_n": float(np.abs(ds.normal_n - ds.solver_normal_n).max()),
        },
        "network": {
            "test": net_test,
            "train": parts["train"],
            "val": parts["val"],
            "epochs": len(res.history["train"]),
            "best_epoch": res.best_epoch,
            "stop_reason": res.stop_reason,
            "train_time_s": res.train_time_s,
            "split_sizes": {k: int(len(v)) for k, v in res.split.items()},
        },
        "scipy_lm": {"test": scipy_test, "train_time_s": t_lm, "nfev": nfev, "early_stopping": False},
        "network_unseen_cycles": {
            "test": cycles_test,
            "n_test": int(len(held["test"])),
            "epochs": res_cycles.best_epoch,
        },
        "analytic_eq6": analytic,
        "slip": {
            "mu": mu,
            "kappa": kappa,
            "calibration": cal_rates,
            "held_out": test_rates,
            "n_lifts": n_lifts,
            "lift_time_s": t_lifts,
            "detector": {"min_samples": detector.min_samples, "smooth_samples": detector.smooth_samples},
        },
        "figures": figures,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--lifts", type=int, default=100, help="lifts for calibration and as many held out")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    hand = make_hand("tendon3")
    results = [
        run(v, tac, args.seed, args.lifts, not args.no_plots) for v, tac in (("noise_free", None), ("noisy", NOISY))
    ]
    rows = []
    for r in results:
        n, a = r["network"], r["analytic_eq6"]
        rows.append(
            {
                "variant": r["variant"],
                "model": "ANN 1-15-3 (trainlm)",
                "test MSE (N^2)": n["test"]["mse"],
                "R thumb/index/middle": " / ".join(f"{x:.5f}" for x in n["test"]["r_per_output"]),
                "train time (s)": n["train_time_s"],
            }
        )
        rows.append(
            {
                "variant": r["variant"],
                "model": "ANN, MINPACK LM",
                "test MSE (N^2)": r["scipy_lm"]["test"]["mse"],
                "R thumb/index/middle": " / ".join(f"{x:.5f}" for x in r["scipy_lm"]["test"]["r_per_output"]),
                "train time (s)": r["scipy_lm"]["train_time_s"],
            }
        )
        rows.append(
            {
                "variant": r["variant"],
                "model": "ANN, 2 unseen cycles",
                "test MSE (N^2)": r["network_unseen_cycles"]["test"]["mse"],
                "R thumb/index/middle": " / ".join(
                    f"{x:.5f}" for x in r["network_unseen_cycles"]["test"]["r_per_output"]
                ),
                "train time (s)": "",
            }
        )
        for f, label in (("none", "eq. 6, tau_f = 0"), ("phase", "eq. 6, tau_f signed by phase")):
            rows.append(
                {
                    "variant": r["variant"],
                    "model": label,
                    "test MSE (N^2)": a[f]["mse"],
                    "R thumb/index/middle": " / ".join(f"{x:.5f}" for x in a[f]["r_per_output"]),
                    "train time (s)": "",
                }
            )
    rows.append({"variant": "paper", "model": "ANN 1-15-3 (MATLAB trainlm)", "test MSE (N^2)": PAPER["mse"]})
    print(format_table(rows, ["variant", "model", "test MSE (N^2)", "R thumb/index/middle", "train time (s)"]))
    slip_rows = [
        {
            "variant": r["variant"],
            "kappa": r["slip"]["kappa"],
            "TPR held-out": r["slip"]["held_out"]["tpr"],
            "FPR held-out": r["slip"]["held_out"]["fpr"],
            "slipped/held": f"{r['slip']['held_out']['n_slipped']}/{r['slip']['held_out']['n_held']}",
            "alarm lead (s)": r["slip"]["held_out"]["lead_s"],
        }
        for r in results
    ]
    print()
    print(
        format_table(slip_rows, ["variant", "kappa", "TPR held-out", "FPR held-out", "slipped/held", "alarm lead (s)"])
    )
    payload = {"paper": PAPER, "hand": hand.description, "results": results}
    path = write_json("force_prediction", payload)
    print(f"\nwrote {path}")
    return payload


if __name__ == "__main__":
    main()
