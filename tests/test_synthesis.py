"""Grasp synthesis of seed 003 (eqs. 9.10-9.18) over the hand's own kinematics, and the robust start it gives."""

from __future__ import annotations

import numpy as np
import pytest

from dexgym.envs.grasp_start import check_grasp_start
from dexgym.grasp.robust_pregrasp import robust_hand, robust_pregrasp
from dexgym.grasp.synthesis import GraspSynthesis, SynthesisOptions, TaskWrenches, gravity_task
from dexgym.hands.library import make_hand
from dexgym.objects import make_object

G0 = np.array([[0.0, 0.0, -9.81]])


def test_task_polytope_vertices():
    obj = make_object("bottle")
    task = gravity_task(obj, np.array([[0.0, 0.0, -9.81], [0.0, -9.81, 0.0]]), robustness=0.25)
    assert task.wrenches[0, :3] == pytest.approx([0.0, 0.0, 9.81 * obj.total_mass_kg])  # the contacts push up
    v = task.vertices(0.02)
    assert v.shape == (2 + 12, 6)
    assert np.linalg.norm(v[:2], axis=1) == pytest.approx([1.0, 1.0])
    assert np.abs(v[2:, :3]).max() == pytest.approx(0.25)
    assert np.abs(v[2:, 3:]).max() == pytest.approx(task.moment_robustness)
    moment = TaskWrenches(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.01]]), 0.3).vertices(0.02)
    assert moment[0, 5] == pytest.approx(1.0)  # moments divided by the length, then normalised


@pytest.fixture(scope="module")
def sphere_synthesis():
    hand = make_hand("dlr_hit2")
    obj = make_object("sphere")
    return GraspSynthesis(hand, obj, gravity_task(obj, G0))


def test_task_grasp_closes_on_the_surface_within_the_hand_constraints(sphere_synthesis):
    syn = sphere_synthesis
    start_depth = syn.q_depth(*syn.contacts_numeric(syn.theta0, np.r_[syn.p0, 0.0]))
    stage = syn.task_grasp()
    assert stage.success, stage.violations
    assert stage.q_depth > 0  # force closure (d_Q < 0)
    assert stage.q_depth > start_depth  # eq. 9.10 improved on the closing path's first touch
    tips = syn.kin.fingertip_positions(syn.C @ stage.theta)
    local = (tips - stage.object_pos_palm) @ syn.rot_palm_object(stage.object_yaw_rad)
    gaps = syn.obj.surface_distance(local) - np.array([f.tip_radius_m for f in syn.hand.fingers])
    assert np.abs(gaps).max() < 1e-6  # eq. 9.12: every fingertip on the surface
    lo, hi = syn.ranges[:, 0], syn.ranges[:, 1]
    assert np.all(stage.theta >= lo - 1e-9) and np.all(stage.theta <= hi + 1e-9)  # eq. 9.11
    # the hull's Q depth is the NLP's s (its convex weights are exact at force closure)
    assert stage.nlp_depth == pytest.approx(stage.q_depth, rel=1e-4)


@pytest.mark.expensive
def test_robust_grasp_keeps_the_deviated_contacts_in_the_regions(sphere_synthesis):
    res = sphere_synthesis.solve()
    assert res.robust_stage is not None and res.robust_stage.success
    # the certified placement error: the seed's 4 mm where every region of the task grasp holds a disc that wide,
    # else the largest all do (the sphere's: 2 mm, benchmarks/README.md, issue 18) -- never more than asked for
    assert 0.0 < res.deviation_m <= sphere_synthesis.options.deviation_m + 1e-12
    assert res.deviated_inside  # the seed's four deviated points at that error pass condition (*) exactly
    assert res.robust_stage.compatibility >= res.task_stage.compatibility * (1 - 1e-6)  # eq. 9.15
    assert res.robust_stage.q_depth > 0  # eq. 9.17
    assert np.all(res.final_icr.inscribed_radius_m > 0)


@pytest.mark.expensive
def test_robust_hand_starts_at_the_pregrasp_and_closes_through_the_contacts():
    hand = make_hand("dlr_hit2")
    obj = make_object("cylinder")
    start = robust_pregrasp(hand, obj, G0)
    h = robust_hand(hand, obj, start)
    c = hand.coupling_matrix()
    pinv = np.linalg.pinv(c)
    assert pinv @ h.open_pose == pytest.approx(start.theta_pregrasp)
    assert pinv @ h.close_pose == pytest.approx(start.theta_close)
    offset = np.asarray(h.object_offset_m("cylinder"))
    assert np.asarray(hand.grasp_centre_m) + offset == pytest.approx(start.object_pos_palm)
    # the contact posture lies on the closing path between the pre-grasp and the closing pose
    d = start.theta_close - start.theta_pregrasp
    s = (start.theta_contact - start.theta_pregrasp) @ d / (d @ d)
    assert 0.0 <= s < 1.0
    assert robust_pregrasp(hand, obj, G0) is start  # cached


def test_grasp_start_is_validated():
    assert check_grasp_start("robust") == "robust"
    with pytest.raises(ValueError, match="grasp='open'"):
        check_grasp_start("open")


def test_options_are_validated():
    with pytest.raises(ValueError, match="deviation_m"):
        SynthesisOptions(deviation_m=0.0)
    with pytest.raises(ValueError, match="search_fraction"):
        SynthesisOptions(search_fraction=1.5)
    with pytest.raises(ValueError, match="tendons"):
        GraspSynthesis(make_hand("tendon3"), make_object("sphere"), gravity_task(make_object("sphere"), G0))
