"""The URDF reproduces the reference's check values (../shared/reference/RRC_K1607.md)."""

import numpy as np
import pytest

from rrc_description import k1607_reference as ref
from rrc_description.payload import load_payload
from rrc_description.robot_model import build_model, holding_torque, inertia_matrix, tool_pose
from rrc_description.urdf_builder import URDF_PATH, build_urdf


@pytest.fixture(scope="module")
def model():
    return build_model()


def test_committed_urdf_is_the_generated_one():
    assert URDF_PATH.read_text() == build_urdf()


def test_frames_and_joints_are_named_as_conventions(model):
    assert [model.names[i] for i in range(1, model.njoints)] == list(ref.JOINT_NAMES)
    for frame in ("base_link", *ref.LINK_NAMES, "flange", "tool0"):
        assert model.existFrame(frame), frame


@pytest.mark.parametrize(
    "pose, expected",
    [
        (ref.CHECK_POSE_NOMINAL, ref.CHECK_INERTIA_DIAG_NOMINAL),
        ((0.0,) * 7, ref.CHECK_INERTIA_DIAG_ZERO),
    ],
)
def test_inertia_diagonal_matches_reference(model, pose, expected):
    m = inertia_matrix(model, model.createData(), np.array(pose, float))
    np.testing.assert_allclose(np.diag(m), expected, atol=ref.CHECK_INERTIA_TOL_KG_M2)
    wrist = list(ref.CHECK_WRIST_JOINTS)
    np.testing.assert_allclose(
        np.diag(m)[wrist], np.array(expected)[wrist], rtol=ref.CHECK_WRIST_REL_TOL
    )
    # the corrected unit (1 lb in s^2 = 0.1129848 kg m^2): SAL's g-divided constant gives 9.8x less
    assert np.diag(m)[6] == pytest.approx(0.014 * 0.1129848, rel=1e-6)


def test_inertia_off_diagonal_samples(model):
    m = inertia_matrix(model, model.createData(), np.array(ref.CHECK_POSE_NOMINAL))
    for (i, j), value in ref.CHECK_INERTIA_OFFDIAG_NOMINAL.items():  # 1-based in the reference
        assert m[i - 1, j - 1] == pytest.approx(value, abs=ref.CHECK_INERTIA_TOL_KG_M2)
    assert np.allclose(m, m.T)


@pytest.mark.parametrize("case", list(ref.CHECK_GRAVITY))
def test_gravity_matches_reference_with_its_sign_convention(model, case):
    q, expected = ref.CHECK_GRAVITY[case]
    # The reference lists the torque gravity exerts: minus the holding torque g(q).
    np.testing.assert_allclose(
        -holding_torque(model, model.createData(), np.array(q, float)),
        expected,
        atol=ref.CHECK_GRAVITY_TOL_NM,
    )


def test_zero_pose_is_straight_up(model):
    pose = tool_pose(model, model.createData(), np.zeros(7))
    np.testing.assert_allclose(pose.translation, [-0.142875, 0.0, 1.54424], atol=1e-6)
    np.testing.assert_allclose(pose.rotation, np.eye(3), atol=1e-12)
    assert sum(i.mass for i in model.inertias) == pytest.approx(125.6, abs=0.1)


def test_payload_adds_the_beam_at_the_tool(model):
    beam = load_payload()
    loaded = build_model(beam)
    q = np.array(ref.CHECK_POSE_NOMINAL)
    assert sum(i.mass for i in loaded.inertias) - sum(
        i.mass for i in model.inertias
    ) == pytest.approx(12.2)
    m0 = inertia_matrix(model, model.createData(), q)
    m1 = inertia_matrix(loaded, loaded.createData(), q)
    # Joint 7 turns the beam about tool z: its 1.5 kg m^2 (CM on the axis) is all joint 7 gains.
    assert m1[6, 6] - m0[6, 6] == pytest.approx(1.5, rel=1e-9)
    assert m1[1, 1] - m0[1, 1] > 12.2 * 1.0**2  # the beam's mass sits over a metre from joint 2
    under, over = beam.scaled(0.75), beam.scaled(1.25)
    assert under.mass_kg == pytest.approx(9.15) and over.mass_kg == pytest.approx(15.25)
    assert over.inertia_kg_m2[0][0] == pytest.approx(1.875) and under.com_m == beam.com_m


def test_every_link_is_a_physical_rigid_body(model):
    """Issue 24: each link's inertia about its CM is positive definite and its principal moments
    satisfy the triangle inequality I1 + I2 >= I3 (what Drake, MuJoCo and Gazebo check on load).
    SAL gave a roll module's distal link its axial Izz alone (links 1, 3, 5, 7 failed)."""
    for name in ref.LINK_NAMES:
        inertia = model.inertias[model.getJointId(name.replace("link", "joint"))]
        assert inertia.mass > 0.0, name
        moments = np.linalg.eigvalsh(inertia.inertia)
        assert moments[0] > 0.0, (name, moments)
        tol = 1e-9 * moments[2]
        assert moments[0] + moments[1] >= moments[2] - tol, (name, moments)


# SAL's own assembly (sal-math_float_rrc_k1607_nominal.adb): each roll module's distal Izz alone in
# the distal link, its transverse moments left in the proximal one.
_ROT = -np.pi / 2
SAL_BODIES = (
    (ref.MassPart(53.0, (0.0, -1.90, -1.0), (5.7, 5.5 + 4.1, 3.6), rot_x_rad=_ROT),),
    (
        ref.MassPart(67.5, (-0.70, 0.40, 1.20), (3.6, 2.1, 3.0)),
        ref.MassPart(64.0, (0, 0, 13.25), (5.0, 5.0, 1.4), (-5.625, 0, 0), _ROT),
    ),
    (ref.MassPart(19.0, (1.50, -0.90, -0.50), (1.1, 1.3 + 0.8, 0.94), rot_x_rad=_ROT),),
    (
        ref.MassPart(25.0, (1.25, 0.50, 0.75), (1.0, 1.2, 0.92)),
        ref.MassPart(25.5, (0, 0, 11.25), (2.07, 2.07, 0.15), (4.250, 0, 0), _ROT),
    ),
    (ref.MassPart(7.5, (1.10, -0.70, -0.40), (0.33, 0.39 + 0.8, 0.28), rot_x_rad=_ROT),),
    (ref.MassPart(15.5, (1.50, 0.35, 0.20), (0.58, 0.44, 0.62), extra_mass_kg=-0.5),),
    (ref.MassPart(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.014), extra_mass_kg=0.5),),
)


def test_moving_the_distal_moments_leaves_the_dynamics_as_sal_lumped_them(model):
    """Moving each roll module's distal transverse moment (massless, symmetric about the roll
    axis) from the proximal to the distal link changes neither M(q) nor g(q): they equal SAL's
    lumping to the URDF's 9 printed digits."""
    import pinocchio as pin

    from rrc_description.urdf_builder import body_inertia

    sal = build_model()
    for i, parts in enumerate(SAL_BODIES):
        sal.inertias[i + 1] = pin.Inertia(*body_inertia(parts))
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, (20, 7)):
        np.testing.assert_allclose(
            inertia_matrix(model, model.createData(), q),
            inertia_matrix(sal, sal.createData(), q),
            atol=1e-8,
        )
        np.testing.assert_allclose(
            holding_torque(model, model.createData(), q),
            holding_torque(sal, sal.createData(), q),
            atol=1e-8,
        )
