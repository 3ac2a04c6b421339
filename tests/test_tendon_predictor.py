"""Seed 001's predictor: the squeeze-and-release data, the 1-15-3 Levenberg-Marquardt network, slip detection."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.tendon.experiment import lift_trials, squeeze_release_cycles
from dexgym.tendon.network import (
    ForceNet,
    MinMax,
    divide_random,
    mse,
    regression_r,
    train_levenberg_marquardt,
)
from dexgym.tendon.slip import SlipDetector, calibrate_threshold, detection_rates


@pytest.fixture(scope="module")
def dataset():
    return squeeze_release_cycles(n_samples=900, seed=3)


@pytest.fixture(scope="module")
def trained(dataset):
    return train_levenberg_marquardt(dataset.torque_nm, dataset.normal_n, seed=0)


def test_squeeze_release_data(dataset):
    assert len(dataset) == 900
    assert dataset.normal_n.shape == (900, 3) and dataset.tangential_n.shape == (900, 3, 3)
    assert dataset.joint_pos.shape == (900, 6) and dataset.centroid_tip.shape == (900, 3, 3)
    assert len(dataset.cycles) >= 3 and set(np.unique(dataset.cycle)) == set(range(len(dataset.cycles)))
    for duration, peak in dataset.cycles:
        assert 2.0 <= duration <= 7.0 and 0.07 <= peak <= 0.1
    # fingers open at rest (T = 0), squeezed at the peaks; the thumb presses as hard as both fingers
    rest = dataset.torque_nm < 1e-6
    assert rest.any() and np.all(dataset.normal_n[rest] < 0.05)
    top = dataset.torque_nm > 0.06
    assert np.all(dataset.normal_n[top] > 1.0)
    np.testing.assert_allclose(dataset.normal_n[top, 0], dataset.normal_n[top, 1:].sum(axis=1), rtol=0.05)
    # on its base the object carries no weight: the pads feel almost no shear at the peak
    shear = np.linalg.norm(dataset.tangential_n[top], axis=-1)
    assert np.all(shear < 0.1 * dataset.normal_n[top] + 0.05)
    # pads read the solver's force (no noise): the targets are the physics
    np.testing.assert_allclose(dataset.normal_n, dataset.solver_normal_n, atol=1e-3)
    assert set(np.unique(dataset.phase)) <= {-1, 0, 1}


def test_minmax_and_division():
    x = np.array([[0.0, 10.0], [2.0, 20.0], [4.0, 30.0]])
    m = MinMax.fit(x)
    np.testing.assert_allclose(m.forward(x), [[-1, -1], [0, 0], [1, 1]])
    np.testing.assert_allclose(m.inverse(m.forward(x)), x)
    split = divide_random(1000, np.random.default_rng(0))
    assert [len(split[k]) for k in ("train", "val", "test")] == [700, 150, 150]
    assert len(np.unique(np.concatenate(list(split.values())))) == 1000
    with pytest.raises(ValueError, match="ratios"):
        divide_random(10, np.random.default_rng(0), (0.5, 0.5, 0.5))


def test_analytic_jacobian_matches_finite_differences():
    net = ForceNet(1, 15, 3)
    net.init_nguyen_widrow(np.random.default_rng(1))
    rng = np.random.default_rng(2)
    xn, yn = rng.uniform(-1, 1, (30, 1)), rng.uniform(-1, 1, (30, 3))
    jac = net.jacobian(net.w, xn)
    assert jac.shape == (90, net.n_params) and net.n_params == 15 * 2 + 3 * 16
    num = np.zeros_like(jac)
    for k in range(net.n_params):
        d = np.zeros(net.n_params)
        d[k] = 1e-6
        num[:, k] = (net.residuals(net.w + d, xn, yn) - net.residuals(net.w - d, xn, yn)) / 2e-6
    np.testing.assert_allclose(jac, num, atol=1e-7)


def test_levenberg_marquardt_fits_a_known_function_and_stops_on_validation():
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, 1.0, 600)
    y = np.stack([np.maximum(x - 0.3, 0.0) * 5.0, np.sin(3 * x), x**2], axis=1) + rng.normal(0, 0.01, (600, 3))
    res = train_levenberg_marquardt(x, y, seed=1)
    te = res.split["test"]
    assert mse(res.net, x[te], y[te]) < 5e-4  # near the 1e-4 noise floor
    assert np.all(regression_r(res.net.predict(x[te]), y[te]) > 0.999)
    assert res.stop_reason in {"validation", "epochs", "gradient", "mu"}
    if res.stop_reason == "validation":  # the kept weights are those of the best validation epoch
        best = int(np.argmin(res.history["val"])) + 1
        assert res.best_epoch == best == len(res.history["val"]) - 6
    assert res.history["train"][-1] <= res.history["train"][0]


def test_trainlm_agrees_with_minpack_lm(dataset):
    """Without early stopping, our LM and scipy's MINPACK LM reach the same training error."""
    from scipy.optimize import least_squares

    x, y = dataset.torque_nm[::3], dataset.normal_n[::3]
    n = len(x)
    split = {"train": np.arange(n), "val": np.array([], dtype=int), "test": np.array([], dtype=int)}
    ours = train_levenberg_marquardt(x, y, n_hidden=6, seed=4, split=split, epochs=100)
    net = ForceNet(1, 6, 3)
    net.x_map, net.y_map = MinMax.fit(x[:, None]), MinMax.fit(y)
    rng = np.random.default_rng(4)
    net.init_nguyen_widrow(rng)  # not the same draws: a different start, the same problem
    xn, yn = net.x_map.forward(x[:, None]), net.y_map.forward(y)
    sol = least_squares(
        lambda w: net.residuals(w, xn, yn), net.w, jac=lambda w: net.jacobian(w, xn), method="lm", max_nfev=300
    )
    net.w = sol.x
    ours_mse, minpack_mse = mse(ours.net, x, y), mse(net, x, y)
    assert ours_mse < 3e-3 and minpack_mse < 3e-3
    assert ours_mse < 2.0 * minpack_mse and minpack_mse < 2.0 * ours_mse


def test_network_predicts_the_grasp_forces(trained, dataset):
    te = trained.split["test"]
    pred = trained.net.predict(dataset.torque_nm[te])
    assert mse(trained.net, dataset.torque_nm[te], dataset.normal_n[te]) < 2e-2  # the paper's MSE
    assert np.all(regression_r(pred, dataset.normal_n[te]) >= 0.99)
    assert trained.train_time_s < 30.0


def test_bad_training_input():
    with pytest.raises(ValueError, match="samples"):
        train_levenberg_marquardt(np.zeros(10), np.zeros((9, 3)))
    with pytest.raises(ValueError, match="finite"):
        train_levenberg_marquardt(np.full(10, np.nan), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="not trained"):
        ForceNet().predict(np.zeros(3))
    with pytest.raises(ValueError, match="n_hidden"):
        ForceNet(1, 0, 3)
    with pytest.raises(ValueError, match="sample_hz"):
        squeeze_release_cycles(sample_hz=33.0)
    with pytest.raises(ValueError, match="peak_torque_nm"):
        squeeze_release_cycles(peak_torque_nm=(0.1, 0.5))


def test_utilisation_by_hand():
    det = SlipDetector(lambda t: np.tile([2.0, 1.0, 1.0], (len(t), 1)), mu=0.5, kappa=0.9, smooth_samples=1)
    shear = np.zeros((3, 3, 3))
    shear[0, :, 1] = [0.2, 0.1, 0.1]  # 0.4 N over mu * 4 N = 2 N -> 0.2
    shear[1, :, 2] = [1.0, 0.5, 0.5]  # 2 N / 2 N -> 1.0
    shear[2, 0, :] = [0.0, 0.6, 0.8]  # |(0.6, 0.8)| = 1 -> 0.5
    np.testing.assert_allclose(det.utilisation(np.zeros(3), shear), [0.2, 1.0, 0.5])
    np.testing.assert_array_equal(det.alarms(np.zeros(3), shear), [False, True, False])
    smooth = SlipDetector(det.predict_normal, mu=0.5, kappa=0.9, smooth_samples=2)
    np.testing.assert_array_equal(smooth.alarms(np.zeros(3), shear), [False, False, False])  # (0.2+1)/2, (1+.5)/2
    with pytest.raises(ValueError, match="mu"):
        SlipDetector(det.predict_normal, mu=0.0)
    with pytest.raises(ValueError, match="min_samples"):
        SlipDetector(det.predict_normal, mu=0.3, min_samples=0)


def test_slip_detection_on_lifts(trained):
    """A firm grip on a light object holds, a weak one on a heavy object slips; the detector tells them apart."""
    held = lift_trials(3, seed=5, torque_range_nm=(0.06, 0.07), mass_range_kg=(0.1, 0.15), sample_hz=100)
    slipped = lift_trials(3, seed=6, torque_range_nm=(0.02, 0.025), mass_range_kg=(0.35, 0.4), sample_hz=100)
    assert not any(t.slipped for t in held) and all(t.slipped for t in slipped)
    for t in held:
        assert t.displacement_m[t.release_index :].max() < 0.002
    det = SlipDetector(trained.net.predict, mu=0.3)
    kappa, rates = calibrate_threshold(det, held + slipped)
    assert rates["tpr"] == 1.0 and rates["fpr"] == 0.0
    assert 0.8 <= kappa <= 1.05
    rates = detection_rates(det, held + slipped, 1.0)
    assert rates["tpr"] == 1.0 and rates["fpr"] == 0.0 and rates["lead_s"] >= 0.0
    for t in slipped:  # the alarm comes after the base began to drop
        assert det.first_alarm(t) >= t.release_index


@pytest.mark.expensive
def test_force_prediction_benchmark_targets(tmp_path, monkeypatch, load_benchmark):
    bench = load_benchmark("force_prediction")
    monkeypatch.setattr(bench, "write_json", lambda name, payload: tmp_path / f"{name}.json")
    monkeypatch.setattr(bench, "RESULTS_DIR", tmp_path)
    out = bench.main(["--no-plots", "--lifts", "60"])
    for r in out["results"]:
        net = r["network"]["test"]
        assert net["mse"] < 2e-2 and min(net["r_per_output"]) >= 0.99
        assert r["slip"]["held_out"]["tpr"] >= 0.95 and r["slip"]["held_out"]["fpr"] <= 0.05
