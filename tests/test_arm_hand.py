"""Closed forms written by hand from the geometry, against the generated models.

Paper arm: Table I with slender rods (inertia m l^2 / 12 about the CoM, normal to the rod) and the
CoMs at mid-length; yaw q1 about the vertical, elevations q2 and q3 (paper-notes). Planar arm: the
textbook two-link arm of Spong, Hutchinson & Vidyasagar in the vertical plane.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coopgen import load_model

G0 = 9.81
STATES = 200
TOL = 1e-12

# --- the paper's arm, from Table I ----------------------------------------------------------
D1, L2, L3 = 0.5, 0.4, 0.3
M2, M3 = 3.0, 1.0
LC2, LC3 = L2 / 2, L3 / 2
I2, I3 = M2 * L2**2 / 12, M3 * L3**2 / 12
ID = 0.03


def paper_pi() -> np.ndarray:
    """Eq. 33 (corrected, one arm) from the physical values."""
    return np.array(
        [ID, M2 * LC2**2 + I2, M3 * L2**2, M3 * L2 * LC3, M3 * LC3**2 + I3, M2 * LC2, M3 * L2, M3 * LC3]
    )


def paper_H(q: np.ndarray) -> np.ndarray:
    """From the kinetic energy of the yaw post (Id), and of each rod: m v_c^2 / 2 with the CoM on a
    circle of radius r = horizontal distance from the yaw axis, plus I w^2 / 2 for the rod's two
    transverse rates (q1' c and the elevation rate; the spin about the rod has no inertia)."""
    _, q2, q3 = q
    c2, c3, c23 = np.cos(q2), np.cos(q3), np.cos(q2 + q3)
    h11 = ID + (M2 * LC2**2 + I2) * c2**2 + M3 * (L2 * c2 + LC3 * c23) ** 2 + I3 * c23**2
    h22 = M2 * LC2**2 + I2 + M3 * (L2**2 + LC3**2 + 2 * L2 * LC3 * c3) + I3
    h23 = M3 * (LC3**2 + L2 * LC3 * c3) + I3
    h33 = M3 * LC3**2 + I3
    return np.array([[h11, 0, 0], [0, h22, h23], [0, h23, h33]])


def paper_C(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Christoffel symbols of paper_H worked out by hand. With A = dH11/dq2 / 2, B = dH11/dq3 / 2,
    D = -dH23/dq3 = m3 l2 lc3 s3 the only non-zero symbols give the matrix below."""
    _, q2, q3 = q
    s2, c2, s3 = np.sin(q2), np.cos(q2), np.sin(q3)
    s23, c23 = np.sin(q2 + q3), np.cos(q2 + q3)
    k2 = M2 * LC2**2 + I2 + M3 * L2**2
    k5 = M3 * LC3**2 + I3
    k4 = M3 * L2 * LC3
    A = -k2 * s2 * c2 - k4 * np.sin(2 * q2 + q3) - k5 * s23 * c23
    B = -k4 * c2 * s23 - k5 * s23 * c23
    D = k4 * s3
    w1, w2, w3 = qd
    return np.array(
        [
            [A * w2 + B * w3, A * w1, B * w1],
            [-A * w1, -D * w3, -D * (w2 + w3)],
            [-B * w1, D * w2, 0.0],
        ]
    )


def paper_G(q: np.ndarray) -> np.ndarray:
    """From V = g (m2 z_c2 + m3 z_c3), z_c2 = d1 + lc2 s2, z_c3 = d1 + l2 s2 + lc3 s23."""
    _, q2, q3 = q
    c2, c23 = np.cos(q2), np.cos(q2 + q3)
    return G0 * np.array([0.0, (M2 * LC2 + M3 * L2) * c2 + M3 * LC3 * c23, M3 * LC3 * c23])


def paper_Y(q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Column k is the coefficient of pi_k in H a + C v + G, read off the forms above."""
    _, q2, q3 = q
    s2, c2, s3, c3 = np.sin(q2), np.cos(q2), np.sin(q3), np.cos(q3)
    s23, c23 = np.sin(q2 + q3), np.cos(q2 + q3)
    s223 = np.sin(2 * q2 + q3)
    w1, w2, w3 = qd
    v1, v2, v3 = v
    a1, a2, a3 = a
    col1 = [a1, 0, 0]
    col2 = [c2**2 * a1 - s2 * c2 * (w2 * v1 + w1 * v2), a2 + s2 * c2 * w1 * v1, 0]
    col4 = [
        2 * c2 * c23 * a1 - s223 * (w2 * v1 + w1 * v2) - c2 * s23 * (w3 * v1 + w1 * v3),
        2 * c3 * a2 + c3 * a3 + s223 * w1 * v1 - s3 * w3 * v2 - s3 * (w2 + w3) * v3,
        c3 * a2 + c2 * s23 * w1 * v1 + s3 * w2 * v2,
    ]
    col5 = [
        c23**2 * a1 - s23 * c23 * (w2 * v1 + w1 * v2 + w3 * v1 + w1 * v3),
        a2 + a3 + s23 * c23 * w1 * v1,
        a2 + a3 + s23 * c23 * w1 * v1,
    ]
    col6 = [0, G0 * c2, 0]
    col8 = [0, G0 * c23, G0 * c23]
    # pi3 = m3 l2^2 enters exactly where pi2 does, pi7 = m3 l2 exactly where pi6 does.
    return np.array([col1, col2, col2, col4, col5, col6, col6, col8], dtype=float).T


def paper_tool(q: np.ndarray) -> np.ndarray:
    q1, q2, q3 = q
    r = L2 * np.cos(q2) + L3 * np.cos(q2 + q3)
    return np.array([r * np.cos(q1), r * np.sin(q1), D1 + L2 * np.sin(q2) + L3 * np.sin(q2 + q3)])


@pytest.fixture(scope="module")
def paper():
    return load_model("paper-arm")


def _states(n: int, seed: int, count: int = STATES):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield tuple(rng.uniform(-np.pi, np.pi, n) for _ in range(4))


def test_paper_parameters_from_geometry(paper):
    assert paper.param_names == [f"pi{k}" for k in range(1, 9)]
    np.testing.assert_allclose(paper.param_sets["nominal"], paper_pi(), rtol=0, atol=1e-15)


def test_paper_H_C_G_hand(paper):
    for q, qd, _, _ in _states(3, 1):
        np.testing.assert_allclose(paper.H(q), paper_H(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(paper.C(q, qd), paper_C(q, qd), rtol=0, atol=TOL)
        np.testing.assert_allclose(paper.G(q), paper_G(q), rtol=0, atol=TOL)


def test_paper_Y_hand(paper):
    pi = paper_pi()
    for q, qd, v, a in _states(3, 2):
        Y = paper.Y(q, qd, v, a)
        np.testing.assert_allclose(Y, paper_Y(q, qd, v, a), rtol=0, atol=TOL)
        # And Y pi is the hand-written dynamics in the velocity slot v.
        hand = paper_H(q) @ a + paper_C(q, qd) @ v + paper_G(q)
        np.testing.assert_allclose(Y @ pi, hand, rtol=0, atol=TOL)


def test_paper_tool_point_hand(paper):
    for q, _, _, _ in _states(3, 3):
        np.testing.assert_allclose(paper.tool_position(q), paper_tool(q), rtol=0, atol=TOL)


# --- the planar two-link arm (Spong, Hutchinson & Vidyasagar) ---------------------------------
PL1, PL2, PLC1, PLC2 = 1.0, 0.8, 0.45, 0.35
PM1, PM2, PI1, PI2 = 2.0, 1.5, 0.18, 0.09


def spong_H(q: np.ndarray) -> np.ndarray:
    c2 = np.cos(q[1])
    d11 = PM1 * PLC1**2 + PM2 * (PL1**2 + PLC2**2 + 2 * PL1 * PLC2 * c2) + PI1 + PI2
    d12 = PM2 * (PLC2**2 + PL1 * PLC2 * c2) + PI2
    d22 = PM2 * PLC2**2 + PI2
    return np.array([[d11, d12], [d12, d22]])


def spong_C(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    h = -PM2 * PL1 * PLC2 * np.sin(q[1])
    return np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])


def spong_G(q: np.ndarray) -> np.ndarray:
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    phi2 = PM2 * PLC2 * G0 * c12
    return np.array([(PM1 * PLC1 + PM2 * PL1) * G0 * c1 + phi2, phi2])


def spong_theta() -> np.ndarray:
    return np.array(
        [
            PM1 * PLC1**2 + PM2 * (PL1**2 + PLC2**2) + PI1 + PI2,
            PM2 * PL1 * PLC2,
            PM2 * PLC2**2 + PI2,
            PM1 * PLC1 + PM2 * PL1,
            PM2 * PLC2,
        ]
    )


def spong_Y(q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    s2, c2 = np.sin(q[1]), np.cos(q[1])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array(
        [
            [
                a[0],
                2 * c2 * a[0] + c2 * a[1] - s2 * qd[1] * v[0] - s2 * (qd[0] + qd[1]) * v[1],
                a[1],
                G0 * c1,
                G0 * c12,
            ],
            [0.0, c2 * a[0] + s2 * qd[0] * v[0], a[0] + a[1], 0.0, G0 * c12],
        ]
    )


@pytest.fixture(scope="module")
def planar():
    return load_model("planar-2link")


def test_planar_parameters_from_geometry(planar):
    assert planar.param_names == ["theta1", "theta2", "theta3", "theta4", "theta5"]
    np.testing.assert_allclose(planar.param_sets["nominal"], spong_theta(), rtol=0, atol=1e-15)


def test_planar_textbook_H_C_G(planar):
    for q, qd, _, _ in _states(2, 4):
        np.testing.assert_allclose(planar.H(q), spong_H(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(planar.C(q, qd), spong_C(q, qd), rtol=0, atol=TOL)
        np.testing.assert_allclose(planar.G(q), spong_G(q), rtol=0, atol=TOL)


def test_planar_textbook_Y(planar):
    for q, qd, v, a in _states(2, 5):
        Y = planar.Y(q, qd, v, a)
        np.testing.assert_allclose(Y, spong_Y(q, qd, v, a), rtol=0, atol=TOL)
        hand = spong_H(q) @ a + spong_C(q, qd) @ v + spong_G(q)
        np.testing.assert_allclose(Y @ spong_theta(), hand, rtol=0, atol=TOL)


def test_planar_tool_point_hand(planar):
    for q, _, _, _ in _states(2, 6):
        x = PL1 * np.cos(q[0]) + PL2 * np.cos(q[0] + q[1])
        z = PL1 * np.sin(q[0]) + PL2 * np.sin(q[0] + q[1])
        np.testing.assert_allclose(planar.tool_position(q), [x, 0.0, z], rtol=0, atol=TOL)


def test_paper_base_parameters_follow_from_the_hand_regressor(paper):
    """In the hand regressor pi3's column is pi2's and pi7's is pi6's, and nothing else is
    dependent: six base parameters, pi2 + pi3 and pi6 + pi7 among them."""
    Y = np.vstack([paper_Y(*s) for s in _states(3, 7, count=40)])
    assert np.linalg.matrix_rank(Y, tol=1e-9 * np.linalg.norm(Y, 2)) == 6
    base = dataclasses.asdict(paper.info.base_parameters)
    assert base["rank"] == 6
    assert base["expressions"] == ["pi1", "pi2 + pi3", "pi4", "pi5", "pi6 + pi7", "pi8"]


def test_planar_textbook_parameters_are_all_identifiable(planar):
    Y = np.vstack([spong_Y(*s) for s in _states(2, 8, count=40)])
    assert np.linalg.matrix_rank(Y, tol=1e-9 * np.linalg.norm(Y, 2)) == 5
    assert planar.info.base_parameters.expressions == planar.param_names
