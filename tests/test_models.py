"""Tests of armcontrol.models: the two-link arm against its closed-form Lagrangian dynamics,
structural properties of every shipped robot, the PUMA 560 data, perturbations, energy,
friction and the DH builder's validation."""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import InvalidParameterError, JointLockError, ModelError
from armcontrol.models import (
    ROBOTS,
    DHLink,
    JointFriction,
    LinkInertial,
    Manipulator,
    check_physical_inertials,
    dh_transform,
    from_dh,
    load_robot,
    puma560,
    puma560_3dof,
    two_link_arm,
)
from armcontrol.models.robots import (
    PUMA560_DH,
    PUMA560_INERTIALS,
    TWO_LINK_LENGTHS,
    TWO_LINK_MASSES,
)

G0 = 9.81
N_RANDOM = 200


# --------------------------------------------------------------------------------------------
# the two-link arm in closed form (standard planar two-link, Spong–Hutchinson–Vidyasagar)
# --------------------------------------------------------------------------------------------

L1, L2 = TWO_LINK_LENGTHS
M1, M2 = TWO_LINK_MASSES
LC1, LC2 = L1 / 2, L2 / 2
I1, I2 = M1 * L1**2 / 12, M2 * L2**2 / 12


def closed_M(q: np.ndarray) -> np.ndarray:
    c2 = np.cos(q[1])
    m11 = M1 * LC1**2 + I1 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    return np.array([[m11, m12], [m12, m22]])


def closed_h(q: np.ndarray) -> float:
    """h = −m2 l1 lc2 sin q2 = ∂M12/∂q2 = ½ ∂M11/∂q2."""
    return -M2 * L1 * LC2 * np.sin(q[1])


def closed_C(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C_kj = Σ_i Γ_kij q̇_i (Christoffel construction; Ṁ − 2C skew)."""
    h = closed_h(q)
    return np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])


def closed_gamma(q: np.ndarray) -> np.ndarray:
    """Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i); nonzero: Γ_112 = Γ_121 = Γ_122 = h,
    Γ_211 = −h (0-based below)."""
    h = closed_h(q)
    g = np.zeros((2, 2, 2))
    g[0, 0, 1] = g[0, 1, 0] = g[0, 1, 1] = h
    g[1, 0, 0] = -h
    return g


def closed_G(q: np.ndarray) -> np.ndarray:
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(M1 * LC1 + M2 * L1) * G0 * c1 + M2 * LC2 * G0 * c12, M2 * LC2 * G0 * c12])


def closed_potential(q: np.ndarray) -> float:
    """Σ m_i g y_ci with the zero at the base origin."""
    y1 = LC1 * np.sin(q[0])
    y2 = L1 * np.sin(q[0]) + LC2 * np.sin(q[0] + q[1])
    return M1 * G0 * y1 + M2 * G0 * y2


def closed_kinetic(q: np.ndarray, dq: np.ndarray) -> float:
    """½ Σ (m_i |v_ci|² + I_i ω_i²) from the centre-of-mass velocities, not from M."""
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    w1, w12 = dq[0], dq[0] + dq[1]
    v1 = LC1 * w1 * np.array([-s1, c1])
    v2 = L1 * w1 * np.array([-s1, c1]) + LC2 * w12 * np.array([-s12, c12])
    return 0.5 * (M1 * v1 @ v1 + I1 * w1**2 + M2 * v2 @ v2 + I2 * w12**2)


@pytest.fixture(scope="module")
def two_link_states() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(20240601)
    q = rng.uniform(-np.pi, np.pi, size=(N_RANDOM, 2))
    dq = rng.uniform(-3.0, 3.0, size=(N_RANDOM, 2))
    return q, dq


def test_two_link_mass_matrix_closed_form(two_link, two_link_states):
    for q, _ in zip(*two_link_states, strict=True):
        np.testing.assert_allclose(two_link.mass_matrix(q), closed_M(q), rtol=0, atol=1e-10)


def test_two_link_gravity_closed_form(two_link, two_link_states):
    for q, _ in zip(*two_link_states, strict=True):
        np.testing.assert_allclose(two_link.gravity_torque(q), closed_G(q), rtol=0, atol=1e-10)


def test_two_link_coriolis_closed_form(two_link, two_link_states):
    """C q̇ always; and C itself equals the Christoffel form (for two links Pinocchio's
    computeCoriolisMatrix coincides with it: checked here, max difference ~4e-16)."""
    for q, dq in zip(*two_link_states, strict=True):
        C = two_link.coriolis_matrix(q, dq)
        np.testing.assert_allclose(C @ dq, closed_C(q, dq) @ dq, rtol=0, atol=1e-10)
        np.testing.assert_allclose(C, closed_C(q, dq), rtol=0, atol=1e-10)


def test_two_link_nonlinear_effects_and_christoffel_closed_form(two_link, two_link_states):
    for q, dq in zip(*two_link_states, strict=True):
        n_expected = closed_C(q, dq) @ dq + closed_G(q)
        np.testing.assert_allclose(
            two_link.nonlinear_effects(q, dq), n_expected, rtol=0, atol=1e-10
        )
        np.testing.assert_allclose(two_link.christoffel(q), closed_gamma(q), rtol=0, atol=1e-10)


def test_two_link_energies_by_hand(two_link, two_link_states):
    for q, dq in zip(*two_link_states, strict=True):
        assert two_link.potential_energy(q) == pytest.approx(closed_potential(q), abs=1e-10)
        assert two_link.kinetic_energy(q, dq) == pytest.approx(closed_kinetic(q, dq), abs=1e-10)


def test_two_link_pose_conventions(two_link):
    """q = 0 horizontal along +x: G is maximal and the arm's potential energy is zero;
    'down' (q1 = −π/2) hangs: G = 0 and PE = −(m1 lc1 + m2 (l1 + lc2)) g."""
    np.testing.assert_allclose(
        two_link.gravity_torque([0.0, 0.0]),
        [(M1 * LC1 + M2 * (L1 + LC2)) * G0, M2 * LC2 * G0],
        atol=1e-12,
    )
    down = two_link.poses["down"]
    np.testing.assert_allclose(two_link.gravity_torque(down), 0.0, atol=1e-12)
    assert two_link.potential_energy(down) == pytest.approx(
        -(M1 * LC1 + M2 * (L1 + LC2)) * G0, abs=1e-12
    )
    np.testing.assert_allclose(two_link.gravity, [0.0, -G0, 0.0])


# --------------------------------------------------------------------------------------------
# structural properties of every shipped robot
# --------------------------------------------------------------------------------------------

N_STRUCT = 150


def test_mass_matrix_symmetric_positive_definite(any_robot, sample_states):
    rng = np.random.default_rng(1)
    qs, _ = sample_states(any_robot, rng, N_STRUCT)
    for q in qs:
        M = any_robot.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


def test_mdot_minus_2c_skew_symmetric(any_robot, sample_states):
    """Ṁ by central differences along q̇: Ṁ ≈ (M(q + ε q̇) − M(q − ε q̇)) / 2ε.

    Error budget with ε = 1e-5: truncation ε²|q̇|³|∂³M|/6 ≲ 1e-10 · 4³ · 5 / 6 ≈ 5e-9
    (|q̇| ≤ 4 rad/s, third derivatives of M are of the size of M, ≤ ~5 kg·m²), rounding
    ~1e-16 · |M| / ε ≈ 5e-11 (observed: ≤ 4.3e-9 over these states). Tolerance
    1e-7 · max(1, |M|·|q̇|), a factor 20 above the budget. A factorisation with the right C q̇
    but not the skew form, e.g. for two links C' = [[2h q̇₂, h q̇₂], [−h q̇₁, 0]], leaves
    |S + Sᵀ| = O(|h| |q̇|) ~ 1.
    """
    rng = np.random.default_rng(2)
    qs, dqs = sample_states(any_robot, rng, N_STRUCT)
    eps = 1e-5
    for q, dq in zip(qs, dqs, strict=True):
        mdot = (any_robot.mass_matrix(q + eps * dq) - any_robot.mass_matrix(q - eps * dq)) / (
            2 * eps
        )
        S = mdot - 2.0 * any_robot.coriolis_matrix(q, dq)
        scale = max(1.0, np.abs(any_robot.mass_matrix(q)).max() * np.abs(dq).max())
        assert np.abs(S + S.T).max() <= 1e-7 * scale
        # ...and C q̇ is the velocity part of N
        np.testing.assert_allclose(
            any_robot.coriolis_matrix(q, dq) @ dq + any_robot.gravity_torque(q),
            any_robot.nonlinear_effects(q, dq),
            rtol=0,
            atol=1e-10 * scale,
        )


def test_forward_inverse_dynamics_round_trip(any_robot, sample_states):
    rng = np.random.default_rng(3)
    qs, dqs = sample_states(any_robot, rng, N_STRUCT)
    for q, dq in zip(qs, dqs, strict=True):
        ddq = rng.uniform(-10.0, 10.0, any_robot.n_joints)
        tau = any_robot.inverse_dynamics(q, dq, ddq)
        back = any_robot.forward_dynamics(q, dq, tau)
        assert np.abs(back - ddq).max() <= 1e-9 * np.abs(ddq).max()
        # and τ = M q̈ + N, the definition of inverse dynamics (eq 1)
        np.testing.assert_allclose(
            tau,
            any_robot.mass_matrix(q) @ ddq + any_robot.nonlinear_effects(q, dq),
            rtol=0,
            atol=1e-10 * max(1.0, np.abs(tau).max()),
        )


def test_nonlinear_effects_is_inverse_dynamics_at_zero_acceleration(any_robot, sample_states):
    rng = np.random.default_rng(4)
    qs, dqs = sample_states(any_robot, rng, N_STRUCT)
    zero = np.zeros(any_robot.n_joints)
    for q, dq in zip(qs, dqs, strict=True):
        nle = any_robot.nonlinear_effects(q, dq)
        np.testing.assert_allclose(
            nle, any_robot.inverse_dynamics(q, dq, zero), rtol=0, atol=1e-12 * (1 + abs(nle).max())
        )
        np.testing.assert_allclose(
            any_robot.gravity_torque(q), any_robot.nonlinear_effects(q, zero), rtol=0, atol=1e-12
        )


def test_paper_layout_b_cf_reproduce_n(any_robot, sample_states):
    """N − G = B(q)[q̇q̇] + C_f(q)[q̇²] with columns of B in the order (1,2), (1,3), …, (2,3), …"""
    rng = np.random.default_rng(5)
    n = any_robot.n_joints
    qs, dqs = sample_states(any_robot, rng, 60)
    pairs = [(j, k) for j in range(n) for k in range(j + 1, n)]
    for q, dq in zip(qs, dqs, strict=True):
        B, Cf = any_robot.coriolis_centrifugal_paper(q)
        assert B.shape == (n, n * (n - 1) // 2)
        assert Cf.shape == (n, n)
        products = np.array([dq[j] * dq[k] for j, k in pairs])
        lhs = any_robot.nonlinear_effects(q, dq) - any_robot.gravity_torque(q)
        np.testing.assert_allclose(
            B @ products + Cf @ dq**2, lhs, rtol=0, atol=1e-10 * max(1.0, np.abs(lhs).max())
        )
        gamma = any_robot.christoffel(q)
        np.testing.assert_array_equal(gamma, np.swapaxes(gamma, 1, 2))


def test_christoffel_matches_mass_matrix_derivatives(any_robot, sample_states):
    """Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) with ∂M by central differences
    (ε = 1e-5: truncation ≲ ε² |∂³M| ≈ 1e-9, rounding ≈ 1e-11); tolerance 1e-7."""
    rng = np.random.default_rng(6)
    n = any_robot.n_joints
    qs, _ = sample_states(any_robot, rng, 10)
    eps = 1e-5
    for q in qs:
        dM = np.empty((n, n, n))  # dM[i, j, k] = ∂M_ij / ∂q_k
        for k in range(n):
            e = np.zeros(n)
            e[k] = eps
            dM[:, :, k] = (any_robot.mass_matrix(q + e) - any_robot.mass_matrix(q - e)) / (2 * eps)
        gamma = 0.5 * (dM + np.swapaxes(dM, 1, 2) - np.transpose(dM, (2, 0, 1)))
        np.testing.assert_allclose(any_robot.christoffel(q), gamma, rtol=0, atol=1e-7)


# --------------------------------------------------------------------------------------------
# PUMA 560 data
# --------------------------------------------------------------------------------------------


def _agrees_to_given_digits(values: np.ndarray, given: list[str]) -> None:
    """|value − given| ≤ half a unit of the last digit written."""
    for j, (v, text) in enumerate(zip(values, given, strict=True)):
        decimals = len(text.split(".")[1]) if "." in text else 0
        assert abs(v - float(text)) <= 0.5 * 10.0**-decimals + 1e-12, (j, v, text)


def test_puma_gravity_sanity_figures():
    robot = puma560()
    _agrees_to_given_digits(
        robot.gravity_torque(np.zeros(6)), ["0", "37.48", "0.249", "0", "0", "0"]
    )
    _agrees_to_given_digits(
        robot.gravity_torque(robot.poses["nominal"]), ["0", "31.64", "6.035", "0", "0.0283", "0"]
    )
    # the zeros are zeros, not just "< 0.5"
    np.testing.assert_allclose(robot.gravity_torque(np.zeros(6))[[0, 3, 4, 5]], 0.0, atol=1e-12)


def test_puma_poses_and_limits():
    robot = puma560()
    np.testing.assert_allclose(robot.poses["nominal"], np.deg2rad([0, 45, -180, 0, 45, 0]))
    np.testing.assert_allclose(robot.joint_limits[1], np.deg2rad([-45, 225]))
    assert robot.n_joints == 6
    assert puma560_3dof().n_joints == 3


@pytest.mark.parametrize("rotor", [False, True], ids=["links", "rotor"])
def test_puma_3dof_is_6dof_restricted(rotor):
    full, red = puma560(rotor_inertia=rotor), puma560_3dof(rotor_inertia=rotor)
    rng = np.random.default_rng(7)
    lo, hi = red.joint_limits[:, 0], red.joint_limits[:, 1]
    for _ in range(100):
        q3 = rng.uniform(lo, hi)
        dq3 = rng.uniform(-red.velocity_limits, red.velocity_limits)
        q6 = np.concatenate([q3, np.zeros(3)])
        dq6 = np.concatenate([dq3, np.zeros(3)])
        np.testing.assert_allclose(
            red.mass_matrix(q3), full.mass_matrix(q6)[:3, :3], rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            red.nonlinear_effects(q3, dq3), full.nonlinear_effects(q6, dq6)[:3], rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            red.gravity_torque(q3), full.gravity_torque(q6)[:3], rtol=0, atol=1e-12
        )


def test_puma_rotor_inertia_adds_jm_g2_to_diagonal():
    from armcontrol.models.robots import PUMA560_GEAR_RATIO, PUMA560_MOTOR_INERTIA

    q = np.random.default_rng(8).uniform(-1, 1, 6)
    diff = puma560(rotor_inertia=True).mass_matrix(q) - puma560().mass_matrix(q)
    np.testing.assert_allclose(
        diff, np.diag(PUMA560_MOTOR_INERTIA * PUMA560_GEAR_RATIO**2), atol=1e-12
    )


# --------------------------------------------------------------------------------------------
# perturbed(), pickling
# --------------------------------------------------------------------------------------------


def test_mass_scale_scales_gravity(two_link):
    rng = np.random.default_rng(9)
    heavy = two_link.perturbed(mass_scale=1.3)
    np.testing.assert_allclose(heavy.link_masses(), 1.3 * two_link.link_masses())
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        np.testing.assert_allclose(
            heavy.gravity_torque(q), 1.3 * two_link.gravity_torque(q), rtol=1e-12, atol=1e-12
        )
    # per-link factors: only link 2's share changes when link 1 keeps its mass
    q = np.array([0.4, -0.7])
    part = two_link.perturbed(mass_scale=[1.0, 2.0])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    extra = M2 * G0 * np.array([L1 * c1 + LC2 * c12, LC2 * c12])  # link 2's G, once more
    np.testing.assert_allclose(
        part.gravity_torque(q), two_link.gravity_torque(q) + extra, atol=1e-12
    )
    # the original is unchanged
    np.testing.assert_allclose(two_link.link_masses(), [M1, M2])


def test_payload_at_tool_frame_adds_mp_g_lever(two_link):
    mp = 0.7
    loaded = two_link.perturbed(payload_mass=mp)
    rng = np.random.default_rng(10)
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        extra = mp * G0 * np.array([L1 * c1 + L2 * c12, L2 * c12])
        np.testing.assert_allclose(
            loaded.gravity_torque(q), two_link.gravity_torque(q) + extra, rtol=0, atol=1e-12
        )
        # a point mass at the tip adds m_p J_tipᵀ J_tip to M
        s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
        J = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])
        np.testing.assert_allclose(
            loaded.mass_matrix(q), two_link.mass_matrix(q) + mp * J.T @ J, rtol=0, atol=1e-12
        )
    # an explicit payload_com in the last joint's frame: at the joint-2 axis adds only to G1
    at_elbow = two_link.perturbed(payload_mass=mp, payload_com=[0.0, 0.0, 0.0])
    q = np.array([0.3, 1.1])
    np.testing.assert_allclose(
        at_elbow.gravity_torque(q) - two_link.gravity_torque(q),
        [mp * G0 * L1 * np.cos(q[0]), 0.0],
        atol=1e-12,
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mass_scale": 0.0}, "mass_scale"),
        ({"mass_scale": -1.0}, "mass_scale"),
        ({"mass_scale": float("nan")}, "mass_scale"),
        ({"mass_scale": [1.0, 1.0, 1.0]}, "mass_scale"),
        ({"inertia_scale": 0.0}, "inertia_scale"),
        ({"inertia_scale": float("nan")}, "inertia_scale"),
        ({"payload_mass": -0.1}, "payload_mass"),
        ({"payload_mass": float("nan")}, "payload_mass"),
        ({"payload_mass": 1.0, "payload_com": [0.0, 0.0]}, "payload_com"),
    ],
)
def test_perturbed_validation(two_link, kwargs, name):
    with pytest.raises(InvalidParameterError, match=name):
        two_link.perturbed(**kwargs)


@pytest.mark.parametrize(
    "factory", [two_link_arm, puma560_3dof, lambda: puma560(rotor_inertia=True)]
)
def test_pickle_round_trip(factory):
    robot = factory()
    back = pickle.loads(pickle.dumps(robot))
    q = np.random.default_rng(11).uniform(-1, 1, robot.n_joints)
    dq = np.random.default_rng(12).uniform(-1, 1, robot.n_joints)
    np.testing.assert_array_equal(back.mass_matrix(q), robot.mass_matrix(q))
    np.testing.assert_array_equal(back.nonlinear_effects(q, dq), robot.nonlinear_effects(q, dq))
    assert back.name == robot.name
    np.testing.assert_array_equal(back.joint_limits, robot.joint_limits)
    np.testing.assert_array_equal(back.tool_placement.homogeneous, robot.tool_placement.homogeneous)
    assert back.poses.keys() == robot.poses.keys()


# --------------------------------------------------------------------------------------------
# friction
# --------------------------------------------------------------------------------------------


def test_joint_friction_torque_values():
    f = JointFriction(
        viscous=[0.5, 2.0], coulomb_positive=[0.3, 1.0], coulomb_negative=[-0.4, -0.2]
    )
    np.testing.assert_allclose(f.torque(np.array([2.0, 0.5])), [0.5 * 2.0 + 0.3, 2.0 * 0.5 + 1.0])
    np.testing.assert_allclose(
        f.torque(np.array([-2.0, -0.5])), [-0.5 * 2.0 - 0.4, -2.0 * 0.5 - 0.2]
    )
    np.testing.assert_array_equal(f.torque(np.array([0.0, 0.0])), [0.0, 0.0])
    np.testing.assert_allclose(f.torque(np.array([0.0, -1.0])), [0.0, -2.0 - 0.2])
    np.testing.assert_allclose(f.scaled(2.0).torque(np.array([1.0, -1.0])), [2 * 0.8, 2 * -2.2])
    assert f.n_joints == 2


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (
            {"viscous": [-0.1, 0.0], "coulomb_positive": [0, 0], "coulomb_negative": [0, 0]},
            "viscous",
        ),
        (
            {"viscous": [0, 0], "coulomb_positive": [-1, 0], "coulomb_negative": [0, 0]},
            "coulomb_positive",
        ),
        (
            {"viscous": [0, 0], "coulomb_positive": [0, 0], "coulomb_negative": [0, 0.1]},
            "coulomb_negative",
        ),
        (
            {"viscous": [0, 0], "coulomb_positive": [0, 0, 0], "coulomb_negative": [0, 0]},
            "coulomb_positive",
        ),
        (
            {"viscous": [np.nan, 0], "coulomb_positive": [0, 0], "coulomb_negative": [0, 0]},
            "viscous",
        ),
    ],
)
def test_joint_friction_validation(kwargs, name):
    with pytest.raises(InvalidParameterError, match=name):
        JointFriction(**kwargs)


# --------------------------------------------------------------------------------------------
# DH builder validation
# --------------------------------------------------------------------------------------------

_ROWS = (DHLink(d=0.0, a=0.5, alpha=0.0), DHLink(d=0.0, a=0.4, alpha=0.0))
_GOOD = LinkInertial(1.0, (-0.25, 0.0, 0.0), (0.0, 0.02, 0.02))


def test_dh_wrong_inertial_count():
    with pytest.raises(ModelError, match="inertials"):
        from_dh(_ROWS, [_GOOD])
    with pytest.raises(ModelError, match="links"):
        from_dh([], [])


def test_dh_negative_mass_names_link():
    with pytest.raises(ModelError, match=r"link 2.*mass"):
        from_dh(_ROWS, [_GOOD, LinkInertial(-1.0, (0, 0, 0), (0.1, 0.1, 0.1))])


def test_dh_non_symmetric_inertia_names_link():
    bad = LinkInertial(1.0, (0, 0, 0), [[0.1, 0.01, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]])
    with pytest.raises(ModelError, match=r"link 1.*symmetric"):
        from_dh(_ROWS, [bad, _GOOD])


def test_dh_other_inertial_errors_name_link():
    with pytest.raises(ModelError, match=r"link 2.*com"):
        from_dh(_ROWS, [_GOOD, LinkInertial(1.0, (0.0, 0.0), (0.1, 0.1, 0.1))])
    with pytest.raises(ModelError, match=r"link 'link1' .*\(-0\.1, 0\.1, 0\.1\).*negative"):
        from_dh(_ROWS, [LinkInertial(1.0, (0, 0, 0), (0.1, -0.1, 0.1)), _GOOD])
    with pytest.raises(ModelError, match=r"link 2.*finite"):
        from_dh((_ROWS[0], DHLink(d=float("nan"), a=0.4, alpha=0.0)), [_GOOD, _GOOD])


def test_dh_one_link_inertia_about_axis():
    """A slender bar of length l, mass m, pivoted at one end: M = m l²/3, tool at the tip."""
    arm = from_dh(
        [DHLink(d=0.0, a=0.5, alpha=0.0)],
        [LinkInertial(2.0, (-0.25, 0.0, 0.0), (0.0, 2.0 * 0.25 / 12, 2.0 * 0.25 / 12))],
        gravity=(0.0, 0.0, 0.0),
    )
    np.testing.assert_allclose(arm.mass_matrix([0.7]), [[2.0 * 0.25 / 3]], atol=1e-14)
    np.testing.assert_allclose(arm.gravity_torque([0.7]), [0.0], atol=1e-14)
    np.testing.assert_allclose(arm.tool_placement.translation, [0.5, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"mass_scale": 1.5},
        {"mass_scale": [1.2, 0.8, 1.5], "inertia_scale": [1.0, 2.0, 0.5]},
        {"mass_scale": 1.2, "inertia_scale": 1.2, "payload_mass": 1.0},
    ],
)
def test_perturbed_three_joint_puma_scales_every_physical_link(kwargs) -> None:
    """Links 4-6 are merged into link 3's body; a perturbation must scale each physical link
    (its mass at its own centre of mass), as if the 6-joint arm were perturbed and then locked.
    Scaling the merged body as one would get the parallel-axis terms of links 4-6 wrong."""
    full, three = puma560(), puma560_3dof()

    def per_link(v):
        return [*v, v[-1], v[-1], v[-1]] if isinstance(v, list) else v

    pf = full.perturbed(**{k: per_link(v) for k, v in kwargs.items()})
    p3 = three.perturbed(**kwargs)
    rng = np.random.default_rng(11)
    for _ in range(100):
        q, dq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2, 2, 3)
        q6, dq6 = np.r_[q, 0, 0, 0], np.r_[dq, 0, 0, 0]
        np.testing.assert_allclose(p3.mass_matrix(q), pf.mass_matrix(q6)[:3, :3], atol=1e-12)
        np.testing.assert_allclose(
            p3.nonlinear_effects(q, dq), pf.nonlinear_effects(q6, dq6)[:3], atol=1e-11
        )


# --------------------------------------------------------------------------------------------
# physical inertials: refused at load on every path, naming the link
# --------------------------------------------------------------------------------------------
_PLANAR = tuple(DHLink(d=0.0, a=length, alpha=0.0) for length in (L1, L2))


def test_dh_broken_triangle_inequality_is_refused_then_repaired_exactly(two_link_states):
    """(0, 0.3 I, I) about the c.o.m. is no body (0 + 0.3 I < I). A planar arm only feels the
    moment about its joint axes, so the exact repair exists and the closed forms still hold."""
    rows = [
        LinkInertial(M1, (-LC1, 0.0, 0.0), (0.0, 0.3 * I1, I1)),
        LinkInertial(M2, (-LC2, 0.0, 0.0), (0.0, 0.3 * I2, I2)),
    ]
    with pytest.raises(ModelError) as info:
        from_dh(_PLANAR, rows, gravity=(0.0, -G0, 0.0))
    message = str(info.value)
    for link in (
        "link 'link1' (moved by joint 'joint1')",
        "link 'link2' (moved by joint 'joint2')",
    ):
        assert f"{link}: principal moments" in message
    assert "triangle inequality" in message and "repair_inertials=True" in message
    arm = from_dh(_PLANAR, rows, gravity=(0.0, -G0, 0.0), repair_inertials=True)
    assert check_physical_inertials(arm, strict=False) == []
    for q, _ in zip(*two_link_states, strict=True):
        np.testing.assert_allclose(arm.mass_matrix(q), closed_M(q), rtol=0, atol=1e-10)
        np.testing.assert_allclose(arm.gravity_torque(q), closed_G(q), rtol=0, atol=1e-10)


def test_dh_massless_moving_link_is_refused_at_load():
    """Formerly loaded and failed at t = 1 ms as 'q = nan'."""
    with pytest.raises(ModelError, match=r"link 'link2' \(moved by joint 'joint2'\): mass 0 kg"):
        from_dh(_ROWS, [_GOOD, LinkInertial(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))])


def test_singular_mass_matrix_at_home_names_the_joint():
    """A last link that is a point mass on its own joint axis: q2 moves nothing."""
    on_axis = LinkInertial(1.0, (-0.4, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ModelError, match=r"M\(q\) at q = 0 is singular.*joint 'joint2'"):
        from_dh(_ROWS, [_GOOD, on_axis])
    # a little rotational inertia about the axis is enough
    spun = LinkInertial(1.0, (-0.4, 0.0, 0.0), (1e-4, 1e-4, 1e-4))
    assert from_dh(_ROWS, [_GOOD, spun]).n_joints == 2


def test_any_pinocchio_model_is_checked_by_the_manipulator():
    """The check is in the constructor, so every loader, perturbed() and copy() pass it."""
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "spin")
    # positive diagonal, yet indefinite: principal moments (-0.1, 0.1, 0.3)
    tensor = np.array([[0.1, 0.2, 0.0], [0.2, 0.1, 0.0], [0.0, 0.0, 0.1]])
    model.appendBodyToJoint(j, pin.Inertia(1.0, np.array([0.3, 0, 0]), tensor), pin.SE3.Identity())
    with pytest.raises(ModelError, match=r"mine: .*link 1 \(moved by joint 'spin'\).*negative"):
        Manipulator(model, "mine")


def test_every_shipped_robot_and_its_perturbations_are_rigid_bodies(any_robot):
    assert check_physical_inertials(any_robot, strict=False) == []
    heavy = any_robot.perturbed(mass_scale=0.5, inertia_scale=2.0, payload_mass=1.0)
    assert check_physical_inertials(heavy, strict=False) == []


def _published_puma() -> pin.Model:
    """The PUMA 560 with the inertials as printed (which no Manipulator accepts)."""
    model = puma560().pinocchio_model.copy()
    for i, (row, link) in enumerate(zip(PUMA560_DH, PUMA560_INERTIALS, strict=True), start=1):
        body = pin.Inertia(link.mass, np.array(link.com, dtype=float), link.tensor())
        model.inertias[i] = dh_transform(row).act(body)
    return model


def test_shipped_puma_has_the_dynamics_of_the_published_table(sample_states):
    with pytest.raises(ModelError, match=r"link 'link1'.*mass 0 kg.*link 'link3'.*triangle"):
        from_dh(PUMA560_DH, PUMA560_INERTIALS)
    raw, robot = _published_puma(), puma560()
    data = raw.createData()
    for q, dq in zip(*sample_states(robot, np.random.default_rng(13), 100), strict=True):
        m = pin.crba(raw, data, q)
        np.testing.assert_allclose(
            robot.mass_matrix(q), np.triu(m) + np.triu(m, 1).T, rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            robot.nonlinear_effects(q, dq), pin.nonLinearEffects(raw, data, q, dq), atol=1e-11
        )


# --------------------------------------------------------------------------------------------
# locking joints of a Manipulator
# --------------------------------------------------------------------------------------------
_WRIST = {"joint4": 0.3, "joint5": -0.4, "joint6": 0.5}


@pytest.mark.parametrize("rotor", [False, True], ids=["links", "rotor"])
def test_locked_wrist_is_the_full_arm_restricted(rotor):
    full = puma560(rotor_inertia=rotor)
    arm = full.with_locked_joints(_WRIST)
    assert arm.joint_names == ["joint1", "joint2", "joint3"]
    np.testing.assert_array_equal(arm.joint_limits, full.joint_limits[:3])
    rng = np.random.default_rng(21)
    for _ in range(50):
        q3, dq3 = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2, 2, 3)
        q6, dq6 = np.r_[q3, list(_WRIST.values())], np.r_[dq3, 0, 0, 0]
        np.testing.assert_allclose(arm.mass_matrix(q3), full.mass_matrix(q6)[:3, :3], atol=1e-12)
        np.testing.assert_allclose(
            arm.nonlinear_effects(q3, dq3), full.nonlinear_effects(q6, dq6)[:3], atol=1e-11
        )
    # The tool stays where it was on the arm: frame 3 -> flange through the locked wrist.
    q6 = np.r_[0.1, 0.2, 0.3, list(_WRIST.values())]
    pm = full.pinocchio_model
    data = pm.createData()
    pin.forwardKinematics(pm, data, q6)
    want = data.oMi[3].actInv(data.oMi[6]) * full.tool_placement
    np.testing.assert_allclose(arm.tool_placement.homogeneous, want.homogeneous, atol=1e-14)
    # locked at 0 it is the shipped 3-joint arm, and locking a locked model composes
    zero = full.with_locked_joints(dict.fromkeys(_WRIST, 0.0))
    three = puma560_3dof(rotor_inertia=rotor)
    twice = three.with_locked_joints({"joint3": 0.2})
    once = full.with_locked_joints({"joint3": 0.2, **dict.fromkeys(_WRIST, 0.0)})
    for q in rng.uniform(-1.5, 1.5, (20, 3)):
        np.testing.assert_allclose(zero.mass_matrix(q), three.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(twice.mass_matrix(q[:2]), once.mass_matrix(q[:2]), atol=1e-12)
        np.testing.assert_allclose(
            twice.gravity_torque(q[:2]), once.gravity_torque(q[:2]), atol=1e-12
        )


def test_perturbing_a_locked_arm_scales_every_physical_link():
    full = puma560()
    arm = full.with_locked_joints(_WRIST)
    kwargs = {"mass_scale": [1.2, 0.8, 1.5], "inertia_scale": [1.0, 2.0, 0.5]}
    p3 = arm.perturbed(**kwargs)
    p6 = full.perturbed(**{k: [*v, v[-1], v[-1], v[-1]] for k, v in kwargs.items()})
    rng = np.random.default_rng(22)
    for _ in range(50):
        q3, dq3 = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2, 2, 3)
        q6, dq6 = np.r_[q3, list(_WRIST.values())], np.r_[dq3, 0, 0, 0]
        np.testing.assert_allclose(p3.mass_matrix(q3), p6.mass_matrix(q6)[:3, :3], atol=1e-12)
        np.testing.assert_allclose(
            p3.nonlinear_effects(q3, dq3), p6.nonlinear_effects(q6, dq6)[:3], atol=1e-11
        )


@pytest.mark.parametrize(
    ("locks", "match"),
    [
        (
            {"wrist": 0.0},
            r"lock_joints\['wrist'\]: puma560 has no joint 'wrist'.*'joint1', 'joint2'",
        ),
        ({"joint2": 4.5}, r"lock_joints\['joint2'\]: 4\.5 rad is outside the joint's range"),
        ({"joint2": float("nan")}, r"lock_joints\['joint2'\]: the value must be a finite number"),
        (dict.fromkeys([f"joint{i}" for i in range(1, 7)], 0.0), r"locks every joint"),
    ],
)
def test_lock_errors_name_the_entry(locks, match):
    with pytest.raises(JointLockError, match=match):
        puma560().with_locked_joints(locks)


def test_load_robot_locks_a_shipped_robot_and_refuses_a_tip():
    arm = load_robot("puma560", lock_joints=dict.fromkeys(_WRIST, 0.0))
    q = np.array([0.2, -0.3, 0.4])
    np.testing.assert_allclose(arm.mass_matrix(q), puma560_3dof().mass_matrix(q), atol=1e-12)
    with pytest.raises(JointLockError, match=r"tip_link: puma560 is a serial chain") as info:
        load_robot("puma560", tip_link="link3")
    assert info.value.argument == "tip_link"
    for name in ROBOTS:
        assert load_robot(name).n_joints == ROBOTS[name]().n_joints
