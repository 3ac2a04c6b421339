"""The two-finger expert's rolling contacts (dexgym.experts.two_finger_rolling)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import dexgym  # noqa: F401 - registers the environments
from dexgym.experts import make_expert
from dexgym.experts.two_finger_rolling import RollingContacts, relative_turn
from dexgym.experts.two_finger_steps import beta_jacobian
from dexgym.sdh2.indices import contact_angles
from dexgym.sdh2.objects import generate_object
from dexgym.sdh2.pad import CURVE_RADIUS_M, FLAT_LENGTH_M
from dexgym.sdh2.planar import PlanarHand

Q = np.array([0.3, 0.4, 0.3, 0.4])
S = np.array([0.012, 0.02])


def test_a_move_that_turns_nothing_rolls_nothing_and_zero_radius_is_the_virtual_link():
    planar = PlanarHand()
    comp = np.zeros(2)
    np.testing.assert_allclose(relative_turn(planar, Q, S, comp, Q), 0.0, atol=1e-12)
    fixed = RollingContacts(prior_m=0.0)
    dq = np.array([0.01, -0.02, 0.015, 0.005])
    for a, b in zip(fixed.contacts(planar, Q, S, comp, Q + dq), planar.contacts(Q + dq, S, comp), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(beta_jacobian(planar, Q, S, comp, fixed), beta_jacobian(planar, Q, S, comp))


def test_the_radius_is_learnt_from_measured_rolling_within_its_bounds():
    """Contacts that move along the pads by rho times the relative turn (rho 30 and 5 mm) are read back from
    a prior of 20 mm; a radius beyond ``max_m`` is clipped; ``reset`` returns to the prior."""
    planar, comp = PlanarHand(), np.zeros(2)
    rolling = RollingContacts(prior_m=0.02, prior_weight=1e-4, forgetting=0.95)
    rng = np.random.default_rng(0)
    true = np.array([0.03, 0.005])
    q, s = Q.copy(), S.copy()
    for _ in range(40):
        q1 = q + rng.normal(0.0, 0.01, 4)
        s1 = s + true * relative_turn(planar, q, s, comp, q1)
        rolling.update(planar, q, s, comp, q1, s1)
        q, s = q1, s1
    np.testing.assert_allclose(rolling.radius_m, true, rtol=0.02)
    wide = RollingContacts(prior_m=0.005, max_m=0.01)
    q1 = Q + 0.02
    wide.update(planar, Q, S, comp, q1, S + 0.05 * relative_turn(planar, Q, S, comp, q1))
    assert np.all(wide.radius_m <= 0.01)
    rolling.reset()
    np.testing.assert_array_equal(rolling.radius_m, [0.02, 0.02])
    for bad in ({"prior_m": -0.01}, {"prior_weight": 0.0}, {"forgetting": 1.5}, {"prior_m": 0.1, "max_m": 0.05}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            RollingContacts(**bad)


def test_rolled_contacts_keep_the_contact_angles_where_the_virtual_link_turns_them():
    """A disc held by rolling contacts: the pads' turn moves the contacts along them, so beta changes less than
    the virtual links (the contacts fixed on the pads) predict for the same joint move."""
    planar, comp = PlanarHand(), np.zeros(2)
    dq = np.array([0.0, 0.03, 0.0, 0.0])  # finger 1's distal joint turns its pad
    b0 = contact_angles(*planar.contacts(Q, S, comp))
    fixed = contact_angles(*planar.contacts(Q + dq, S, comp)) - b0
    rolled = contact_angles(*RollingContacts(prior_m=0.02).contacts(planar, Q, S, comp, Q + dq)) - b0
    assert np.all(np.abs(rolled) < np.abs(fixed))  # rolled the wrong way, both would change more


@pytest.mark.parametrize("seed", [6, 9])
def test_the_expert_measures_a_discs_relative_radius_of_curvature(seed):
    """On a disc of radius r the contact rolls with the relative radius 1 / (1/r + kappa_pad): r on the pad's flat
    part, 1 / (1/r + 1/60 mm) on its curved part. The estimate after a 10 deg turn is within 25 % of it."""
    obj = generate_object(seed, "disc")
    env = gym.make("dexgym/TactileRotate-v0", object=obj)
    obs, info = env.reset(seed=seed, options={"gamma_d_deg": 10.0})
    expert = make_expert("tactile_two_finger", env)
    expert.reset(seed)
    for _ in range(150):
        obs, _, term, trunc, info = env.step(expert.act(obs, info))
        if expert.diagnostics["run_over"] or term or trunc:
            break
    assert info["is_success"]
    r = obj.pieces[0].size_m[0]
    s = expert.diagnostics["contact_s_m"]
    expected = [r if s_i <= FLAT_LENGTH_M else 1.0 / (1.0 / r + 1.0 / CURVE_RADIUS_M) for s_i in s]
    np.testing.assert_allclose(expert.diagnostics["rolling_radius_m"], expected, rtol=0.25)
    assert math.isfinite(float(np.sum(expert.diagnostics["rolling_radius_m"])))


def test_rolling_contacts_option_is_checked():
    env = gym.make("dexgym/TactileRotate-v0")
    assert make_expert("tactile_two_finger", env, rolling_contacts=False).rolling is None
    assert make_expert("tactile_two_finger", env, rolling_contacts={"prior_m": 0.01}).rolling.prior_m == 0.01
    with pytest.raises(ValueError, match="rolling_contacts"):
        make_expert("tactile_two_finger", env, rolling_contacts="yes")
