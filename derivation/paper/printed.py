"""The paper's appendix, Eq. 33 and Tables I-IV exactly as printed: a fixture, never a model.

These are the only hand-typed formulas in the project. Each is transcribed symbol for symbol,
errors included (c_2 where c_2^2 belongs, a velocity where an acceleration belongs, an undefined
a_0, l_1 in pi_4, ...); ``errata.py`` compares them with the derivation. Notation as printed:
c_i = cos q_i, s_i = sin q_i, c_23 = cos(q_2 + q_3), s_23 = sin(q_2 + q_3); in y(i, j) the rates are
q' and q''; in y0(i, j) they are q', v0 and a0.
"""

from __future__ import annotations

import sympy as sp

q1, q2, q3 = sp.symbols("q1:4", real=True)
qd1, qd2, qd3 = sp.symbols("qd1:4", real=True)  # q-dot
qdd1, qdd2, qdd3 = sp.symbols("qdd1:4", real=True)  # q-double-dot
v01, v02, v03 = sp.symbols("v01 v02 v03", real=True)
a01, a02, a03 = sp.symbols("a01 a02 a03", real=True)
a0 = sp.Symbol("a0", real=True)  # printed without an index in y0(3, 11)
g = sp.Symbol("g", positive=True)
pi = sp.symbols("pi1:13", real=True)
pi1, pi2, pi3, pi4, pi5, pi6, pi7, pi8, pi9, pi10, pi11, pi12 = pi

c2, c3, c23 = sp.cos(q2), sp.cos(q3), sp.cos(q2 + q3)
s2, s3, s23 = sp.sin(q2), sp.sin(q3), sp.sin(q2 + q3)

# --- Appendix: X(q) ------------------------------------------------------------------------
X = sp.Matrix(
    [
        [pi1 + pi2 * c2**2 + pi3 * c2 + 2 * pi4 * c23 * c2 + pi5 * c23, 0, pi9],
        [0, pi2 + pi3 + 2 * pi4 * c3 + pi5 + pi10, pi4 * c3 + pi5],
        [-pi11, pi4 * c3 + pi5, pi5],
    ]
)

# --- Appendix: h(q, q') ----------------------------------------------------------------------
h = sp.Matrix(
    [
        [
            2 * pi5 * s23 * c23 * (qd2 + qd3),
            (2 * pi2 * s2 * c2 + 2 * pi3 * s2 * c2 + 2 * pi4 * s2 * c23) * qd1,
            (2 * pi4 * c2 * c23) * qd1,
        ],
        [
            -(pi2 * s2 * c2 + pi3 * s2 * c2 + pi4 * s2 * c23 + pi5 * s23 * c23) * qd1,
            2 * pi4 * s3 * qd3,
            pi4 * s3 * qd3,
        ],
        [-(pi4 * c2 * s23 + pi5 * s23 * c23) * qd1, -pi4 * s3 * qd2, 0],
    ]
)

# --- Appendix: G(q) --------------------------------------------------------------------------
G = sp.Matrix([g * pi12, g * pi6 * c2 + g * pi7 * c2 + g * pi8 * c23, g * pi8 * c23])

# --- Appendix: y(i, j), the regressor Y(q, q', q'') of Eq. 9 ---------------------------------
_y = {
    (1, 1): qd1,
    (1, 2): sp.cos(q2) ** 2 * qd1 + 2 * sp.sin(q2) * sp.cos(q2) * qd1 * qd2,
    (1, 3): sp.cos(q2) * qd1 + 2 * sp.sin(q2) * sp.cos(q2) * qd1 * qd2,
    (1, 4): 2 * sp.cos(q2 + q3) * sp.cos(q2) * qd1
    + 2 * sp.cos(q2) * sp.sin(q2 + q3) * qd1 * qd3
    + 2 * sp.sin(q2) * sp.cos(q2 + q3) * qd1 * qd2,
    (1, 5): sp.cos(q2 + q3) * qd1 + 2 * sp.sin(q2 + q3) * sp.cos(q2 + q3) * (qd1 * qd2 + qd1 * qd3),
    (1, 6): 0,
    (1, 7): 0,
    (1, 8): 0,
    (1, 9): qdd3,
    (1, 10): 0,
    (1, 11): 0,
    (1, 12): g,
    (2, 1): 0,
    (2, 2): qdd2 - sp.sin(q2) * sp.cos(q2) * qd1**2,
    (2, 3): qdd2 - sp.sin(q2) * sp.cos(q2) * qd1**2,
    (2, 4): qdd3 * sp.cos(q3)
    + 2 * sp.cos(q3) * qdd2
    - sp.sin(q2) * sp.cos(q2 + q3) * qd1**2
    + sp.sin(q3) * qd3**2
    + 2 * sp.sin(q3) * qd2 * qd3,
    (2, 5): qdd2 + qdd3 - sp.sin(q2 + q3) * sp.cos(q2 + q3) * qd1**2,
    (2, 6): g * sp.cos(q2),
    (2, 7): g * sp.cos(q2),
    (2, 8): g * sp.cos(q2 + q3),
    (2, 9): 0,
    (2, 10): qdd2,
    (2, 11): 0,
    (2, 12): 0,
    (3, 1): 0,
    (3, 2): 0,
    (3, 3): 0,
    (3, 4): sp.cos(q3) * qdd2 - sp.cos(q2) * sp.sin(q2 + q3) * qd1**2 - sp.sin(q3) * qd2**2,
    (3, 5): qdd3 + qdd2 - sp.sin(q2 + q3) * sp.cos(q2 + q3) * qd1**2,
    (3, 6): 0,
    (3, 7): 0,
    (3, 8): g * sp.cos(q2 + q3),
    (3, 9): 0,
    (3, 10): 0,
    (3, 11): -qdd1,
    (3, 12): 0,
}
Y = sp.Matrix(3, 12, lambda i, j: sp.sympify(_y[(i + 1, j + 1)]))

# --- Appendix: y0(i, j), the regressor Y0(q, q', v0, a0) of the control laws -----------------
_y0 = {
    (1, 1): a01,
    (1, 2): sp.cos(q2) ** 2 * a01 + 2 * sp.sin(q2) * sp.cos(q2) * qd1 * v02,
    (1, 3): sp.cos(q2) * a01 + 2 * sp.sin(q2) * sp.cos(q2) * qd1 * v02,
    (1, 4): 2 * sp.cos(q2 + q3) * sp.cos(q2) * a01
    + 2 * sp.cos(q2) * sp.sin(q2 + q3) * qd1 * v03
    + 2 * sp.sin(q2) * sp.cos(q2 + q3) * qd1 * v02,
    (1, 5): sp.cos(q2 + q3) * a01 + 2 * sp.sin(q2 + q3) * sp.cos(q2 + q3) * (qd2 * v01 + v01 * qd3),
    (1, 6): 0,
    (1, 7): 0,
    (1, 8): 0,
    (1, 9): a03,
    (1, 10): 0,
    (1, 11): 0,
    (1, 12): g,
    (2, 1): 0,
    (2, 2): a02 - sp.sin(q2) * sp.cos(q2) * qd1 * v01,
    (2, 3): a02 - sp.sin(q2) * sp.cos(q2) * qd1 * v01,
    (2, 4): a03 * sp.cos(q3)
    + 2 * sp.cos(q3) * a02
    - sp.sin(q2) * sp.cos(q2 + q3) * qd1 * v01
    + sp.sin(q3) * qd3 * v03
    + 2 * sp.sin(q3) * qd3 * v02,
    (2, 5): a02 + a03 - sp.sin(q2 + q3) * sp.cos(q2 + q3) * qd1 * v01,
    (2, 6): g * sp.cos(q2),
    (2, 7): g * sp.cos(q2),
    (2, 8): g * sp.cos(q2 + q3),
    (2, 9): 0,
    (2, 10): a02,
    (2, 11): 0,
    (2, 12): 0,
    (3, 1): 0,
    (3, 2): 0,
    (3, 3): 0,
    (3, 4): sp.cos(q3) * a02 - sp.cos(q2) * sp.sin(q2 + q3) * qd1 * v01 - sp.sin(q3) * qd2 * v02,
    (3, 5): a03 + a02 - sp.sin(q2 + q3) * sp.cos(q2 + q3) * qd1 * v01,
    (3, 6): 0,
    (3, 7): 0,
    (3, 8): g * sp.cos(q2 + q3),
    (3, 9): 0,
    (3, 10): 0,
    (3, 11): -a0,
    (3, 12): 0,
}
Y0 = sp.Matrix(3, 12, lambda i, j: sp.sympify(_y0[(i + 1, j + 1)]))

# --- Eq. 33 ----------------------------------------------------------------------------------
I_d, m2, m3, lc2, lc3, l1, l2, I2, I3 = sp.symbols("Id m2 m3 lc2 lc3 l1 l2 I2 I3", real=True)
I_x, I_y, I_z, m_o = sp.symbols("Ix Iy Iz m_o", real=True)
EQ33 = [
    2 * I_d,
    2 * m2 * lc2**2 + 2 * I2,
    2 * m3 * l2**2,
    2 * m3 * l1 * lc3**2,
    2 * m3 * lc3**2 + 2 * I3,
    2 * m2 * lc2,
    2 * m3 * l2,
    2 * m3 * lc3,
    I_z,
    I_y,
    I_x,
    m_o,
]

# --- Tables (as printed, strings keep the printed digits) ------------------------------------
TABLE1 = {
    "m1": "5",
    "m2": "3",
    "m3": "1",
    "d1": "0.5",
    "l2": "0.4",
    "l3": "0.3",
    "lc2": "0.2",
    "lc3": "0.15",
    "Id": "0.03",
    "Ix": "0.01",
    "Iy": "0.0017",
    "Iz": "0.12",
    "m_o": "0.5",
}
TABLE2 = ["0.03", "0.16", "0.16", "0.06", "0.03", "0.6", "0.4", "0.15", "0.012", "0.0177", "0.0105", "0.5"]
TABLE3 = [
    "0.03",
    "0.352",
    "0.4160",
    "0.1560",
    "0.078",
    "1.3200",
    "1.04",
    "0.39",
    "0.0264",
    "0.0389",
    "0.0231",
    "1.1",
]
TABLE4 = [
    "0.01",
    "0.1920",
    "0.2560",
    "0.0960",
    "0.0480",
    "0.7200",
    "0.6400",
    "0.240",
    "0.0144",
    "0.0212",
    "0.0126",
    "0.6",
]
# Eqs. 31-32: upper bounds of the mass changes (Section VII).
MASS_BOUNDS = {"m_o": "0.6", "m2": "3.6", "m3": "1.6"}
# Section VII: the friction coefficient at the grippers.
FRICTION_MU = "0.15"
