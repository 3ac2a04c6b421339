"""The shared hand builder on hands whose links are shaped (GeomSpec), sprung (SprungTip) or per-actuator controlled:
what the SDH2-like hand needs, checked on small hands whose numbers can be worked out by hand."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dexgym.hands.builder import add_hand, build_hand_spec
from dexgym.hands.model import (
    ActuatorSpec,
    BoxGeom,
    DHRow,
    FingerSpec,
    GeomSpec,
    HandModel,
    JointSpec,
    MeshSpec,
    SprungTip,
)
from dexgym.sdh2.hand import PAD_SOLIDS, PAD_STIFFNESS_N_PER_M, SERVO_TIMECONST_S, sdh2
from dexgym.sdh2.scene import SDH2Scene

_IDENTITY = tuple(tuple(float(v) for v in row) for row in np.eye(4))
#: a 1 cm cube's corners, flat x y z (m)
_CUBE = tuple(float(c) for x in (-0.005, 0.005) for y in (-0.005, 0.005) for z in (-0.005, 0.005) for c in (x, y, z))


def _hand(sprung: SprungTip | None = None, link: tuple[GeomSpec, ...] | None = None, **kwargs) -> HandModel:
    """One finger: a hinge about z and a fingertip frame 5 cm along x."""
    joint = JointSpec("j", DHRow(), (-0.5, 0.5), link_geoms=link)
    finger = FingerSpec("f", _IDENTITY, (joint,), (DHRow(a_m=0.05),), tip_radius_m=0.0, pad=None, sprung_tip=sprung)
    actuator = ActuatorSpec("f_j", 1.0, kp_nm_per_rad=50.0, servo_timeconst_s=kwargs.pop("timeconst", 0.0))
    return HandModel("test", (finger,), (actuator,), (BoxGeom((0.01, 0.02, 0.03), shape=kwargs.pop("palm", "box")),),
                     **kwargs)  # fmt: skip


def test_shaped_links_are_built_as_given() -> None:
    link = (
        GeomSpec("box", (0.02, 0.005, 0.004), (0.02, 0.0, 0.0), name="phalanx"),
        GeomSpec("cylinder", (0.01, 0.002, 0.0), collide=False),
    )
    m = build_hand_spec(_hand(link=link, geom_friction=(0.0, 0.0, 0.0))).compile()
    g = m.geom("f_phalanx")
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX
    np.testing.assert_allclose(g.size, [0.02, 0.005, 0.004])
    np.testing.assert_allclose(g.pos, [0.02, 0.0, 0.0])
    np.testing.assert_allclose(g.friction, 0.0)
    assert (g.contype[0], g.conaffinity[0]) != (0, 0)
    housing = [k for k in range(m.ngeom) if m.geom_type[k] == mujoco.mjtGeom.mjGEOM_CYLINDER]
    assert len(housing) == 1 and m.geom_contype[housing[0]] == m.geom_conaffinity[housing[0]] == 0
    # no capsule link and no fingertip sphere (radius 0); the fingertip site is at the tip frame
    assert not any(m.geom_type[k] == mujoco.mjtGeom.mjGEOM_CAPSULE for k in range(m.ngeom))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.site("f_tip").xpos, [0.05, 0.0, 0.0], atol=1e-12)


def test_hand_friction_reaches_every_hand_geom() -> None:
    """``geom_friction`` is the friction of every hand geom: the default capsule links and the palm too."""
    m = build_hand_spec(_hand(geom_friction=(0.0, 0.0, 0.0))).compile()
    hand_geoms = [k for k in range(m.ngeom) if m.geom_contype[k]]
    assert any(m.geom_type[k] == mujoco.mjtGeom.mjGEOM_CAPSULE for k in hand_geoms)
    np.testing.assert_array_equal(m.geom_friction[hand_geoms], 0.0)


def test_cylinder_palm_is_inscribed_in_its_box() -> None:
    m = build_hand_spec(_hand(palm="cylinder")).compile()
    g = m.geom("palm_geom0")
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    np.testing.assert_allclose(g.size[:2], [0.01, 0.03])  # radius half_size x, half height half_size z


def test_sprung_tip_deflects_by_weight_over_stiffness() -> None:
    """A pad of mass m on a spring k, gravity g along its slide: static compression m g / k."""
    k = 500.0
    tip = SprungTip((GeomSpec("mesh", name="pad", mesh="cube", density_kg_m3=2000.0),), k, 2.0, 0.0, (-0.01, 0.01))
    hand = _hand(sprung=tip, meshes=(MeshSpec("cube", _CUBE),))
    spec = build_hand_spec(hand)
    spec.option.gravity = [-9.81, 0.0, 0.0]  # along the tip frame's -x: compresses the pad
    m = spec.compile()
    d = mujoco.MjData(m)
    mass = m.body("f_pad").mass[0]
    assert mass == pytest.approx(2000.0 * 1e-6, rel=1e-6)  # a 1 cm cube of 2000 kg/m^3
    mujoco.mj_step(m, d, nstep=3000)
    assert d.joint("f_pad").qpos[0] == pytest.approx(-mass * 9.81 / k, rel=1e-3)


def test_control_per_actuator_and_servo_filter() -> None:
    m = build_hand_spec(_hand(timeconst=0.02)).compile()
    assert m.actuator_dyntype[0] == mujoco.mjtDyn.mjDYN_FILTEREXACT
    assert m.actuator_dynprm[0, 0] == pytest.approx(0.02)
    spec = mujoco.MjSpec()
    add_hand(spec, _hand(), control={"f_j": "torque"})
    m = spec.compile()
    assert m.actuator_gainprm[0, 0] == 1.0 and m.actuator_biastype[0] == mujoco.mjtBias.mjBIAS_NONE
    with pytest.raises(ValueError, match="control='force'.*f_j.*expected one of"):
        add_hand(mujoco.MjSpec(), _hand(), control={"f_j": "force"})


def test_bad_shapes_are_refused_with_the_value() -> None:
    with pytest.raises(ValueError, match="kind='cone'"):
        GeomSpec("cone")
    with pytest.raises(ValueError, match="mesh geom names its mesh"):
        GeomSpec("mesh")
    with pytest.raises(ValueError, match="travel_m"):
        SprungTip((), 1.0, 0.0, 0.0, (0.01, -0.01))
    with pytest.raises(ValueError, match="shape='sphere'"):
        BoxGeom((0.01, 0.01, 0.01), shape="sphere")
    tip = SprungTip((GeomSpec("mesh", name="pad", mesh="missing"),), 1.0, 0.0, 0.0, (-0.01, 0.01))
    with pytest.raises(ValueError, match=r"unknown mesh\(es\) \['missing'\]"):
        _hand(sprung=tip)


def test_sdh2_hand_comes_from_the_shared_builder() -> None:
    """The two-finger scene's hand is exactly what add_hand builds from the SDH2 HandModel: pads on their
    springs, the filtered servos, the mirrored axis-0 coupling, frictionless hand geoms."""
    hand = sdh2()
    alone = build_hand_spec(hand).compile()
    scene = SDH2Scene().model
    for f in ("f1", "f3"):
        for solid in PAD_SOLIDS:
            assert scene.geom(f"{f}_{solid}").type[0] == mujoco.mjtGeom.mjGEOM_MESH
            np.testing.assert_array_equal(scene.geom(f"{f}_{solid}").size, alone.geom(f"{f}_{solid}").size)
        assert scene.joint(f"{f}_pad").stiffness[0] == PAD_STIFFNESS_N_PER_M
    assert np.all(scene.actuator_dynprm[: hand.n_actuators, 0] == SERVO_TIMECONST_S)
    eq = scene.equality("couple_f3_rot")
    assert eq.data[1] == -1.0
    hand_geoms = [k for k in range(scene.ngeom) if scene.geom_group[k] == 1]
    assert hand_geoms and np.all(scene.geom_friction[hand_geoms] == 0.0)
    assert alone.nbody == scene.nbody - 1  # the scene adds the object body only


def test_derived_quantities_are_memoised_as_copies() -> None:
    """The coupling, ranges, poses and names are computed once per (frozen) hand; what a caller gets is its own
    copy, so changing it changes nothing for the next caller, and equals a fresh hand's."""
    from dataclasses import replace

    from dexgym.hands import make_hand

    hand = make_hand("dlr_hit2")
    first = hand.open_pose
    first[:] = 99.0
    names = hand.joint_names
    names.append("not a joint")
    ranges = hand.actuated_ranges
    ranges[:] = 0.0
    fresh = replace(hand)  # a new instance: nothing memoised yet
    np.testing.assert_array_equal(hand.open_pose, fresh.open_pose)
    np.testing.assert_array_equal(hand.actuated_ranges, fresh.actuated_ranges)
    assert hand.joint_names == fresh.joint_names and "not a joint" not in hand.joint_names
    mirrored = sdh2()  # a subclass's coupling (the mirrored axis 0) is the one memoised
    assert mirrored.pose_vector({"f1_rot": 0.5})[mirrored.joint_names.index("f3_rot")] == -0.5
