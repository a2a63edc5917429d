"""The carried object as a free rigid body in object-space coordinates, linear in its ten standard
parameters about the object frame's origin, in the object's axes (Pinocchio's order: m, m c,
then the rotational inertia about the origin Ixx, Ixy, Iyy, Ixz, Iyz, Izz).

Velocity: the twist xi = [v; w] in world axes, v the velocity of the object frame's origin (the
arms' tool Jacobians and Pinocchio's LOCAL_WORLD_ALIGNED use the same convention). With
X = diag(R, R) and the body twist xi_b = X^T xi, the body's equations in its own axes are
F_b = M_b xi_b' + xi_b x* (M_b xi_b) with the constant spatial inertia M_b. In world axes:

    M_o = X M_b X^T,
    mu_o(R, xi) = X C_b X^T - M_o [w]^,    C_b u = u x* (M_b xi_b),   [w]^ = diag([w]x, [w]x),
    g_o(R) = X M_b [R^T (0, 0, g); 0],

so that M_o a + mu_o xi + g_o is the wrench (force; moment about the origin, world axes) the arms
must apply. C_b is skew (u x* h is), and M_o' = [w]^ M_o - M_o [w]^, so M_o' - 2 mu_o =
([w]^ M_o + M_o [w]^) - 2 X C_b X^T is skew: the Christoffel-type property the adaptive law needs.
"""

from __future__ import annotations

import casadi as ca

STANDARD = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def skew(w: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def spatial_inertia(pi: ca.SX) -> ca.SX:
    """M_b (6 x 6) from the ten standard parameters: [[m I, -[h]x], [[h]x, I_o]]."""
    m, h = pi[0], pi[1:4]
    Io = ca.vertcat(
        ca.horzcat(pi[4], pi[5], pi[7]),
        ca.horzcat(pi[5], pi[6], pi[8]),
        ca.horzcat(pi[7], pi[8], pi[9]),
    )
    return ca.vertcat(ca.horzcat(m * ca.SX.eye(3), -skew(h)), ca.horzcat(skew(h), Io))


def cross_force_matrix(h: ca.SX) -> ca.SX:
    """The matrix of u -> u x* h for a force h = [f; n]: [[0, -[f]x], [-[f]x, -[n]x]] (skew)."""
    f, n = skew(h[:3]), skew(h[3:])
    return ca.vertcat(ca.horzcat(ca.SX.zeros(3, 3), -f), ca.horzcat(-f, -n))


def object_terms(R: ca.SX, xi: ca.SX, pi: ca.SX, gravity: float) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(M_o, mu_o, g_o) of the module docstring, as SX of R (3 x 3), xi (6) and pi (10)."""
    X = ca.diagcat(R, R)
    Mb = spatial_inertia(pi)
    Mo = X @ Mb @ X.T
    h = Mb @ (X.T @ xi)
    wx = skew(xi[3:])
    mu = X @ cross_force_matrix(h) @ X.T - Mo @ ca.diagcat(wx, wx)
    up = ca.vertcat(R.T @ ca.DM([0.0, 0.0, gravity]), ca.DM.zeros(3, 1))
    return Mo, mu, X @ (Mb @ up)


def object_regressor(R: ca.SX, xi: ca.SX, v: ca.SX, a: ca.SX, gravity: float) -> ca.SX:
    """Y_obj (6 x 10) with Y_obj pi = M_o a + mu_o(R, xi) v + g_o (the terms are linear in pi, so
    Y_obj is their Jacobian in pi)."""
    pi = ca.SX.sym("pi_object", 10)
    Mo, mu, g = object_terms(R, xi, pi, gravity)
    return ca.jacobian(Mo @ a + mu @ v + g, pi)
