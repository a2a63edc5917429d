"""The recursive forms of real arms against Pinocchio, at 1000 random states, through the CasADi
printer (each tape output as an SX Function, evaluated with map).

UR5 and Panda are read from example-robot-data by Pinocchio's URDF parser (Panda's fingers locked
at 0) and the description is built from that model (tests/robots.py); a hand-built chain adds a
prismatic joint along a skew axis, skew revolute axes and a tool on an intermediate link. Every
output must agree to 1e-10 of its largest magnitude. Then two physical properties, independent of
Pinocchio: H' - 2C is skew (H' by CasADi's exact directional derivative of the H Function), and
free motion under forward dynamics conserves energy.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
import robots
from coopgen_derive.derive.recursive import recursive_forms
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.emit.casadi.tape_printer import evaluate_batch, tape_function

STATES = 1000
TOL = 1e-10
ROBOTS = ["ur5", "panda", "mixed_chain"]


@cache
def setup(name: str):
    if name in ROBOTS:
        robot = getattr(robots, name)()
        return robot, recursive_forms(robot.desc)
    desc = load_arm(Path(__file__).resolve().parent.parent / "derivation" / "models" / f"{name}.toml")
    return robots.Robot(desc, None, None, -1), recursive_forms(desc)


@cache
def function(name: str, output: str) -> ca.Function:
    _, forms = setup(name)
    return tape_function(forms.program(output), output, forms.signature(output), [output])


def states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (STATES, n)), *(rng.uniform(-3.0, 3.0, (STATES, n)) for _ in range(4)))


def pinocchio_values(robot, q, qd, v, a, tau) -> dict[str, np.ndarray]:
    m, d, fid = robot.model, robot.data, robot.frame
    out: dict[str, list] = {k: [] for k in ("H", "C", "G", "tau", "qdd", "Y", "J", "Jdot_qd", "p", "R")}
    for x, xd, xa, xt in zip(q, qd, a, tau):
        H = pin.crba(m, d, x)
        out["H"].append(np.triu(H) + np.triu(H, 1).T)  # crba fills the upper triangle
        out["C"].append(pin.computeCoriolisMatrix(m, d, x, xd).copy())
        out["G"].append(pin.computeGeneralizedGravity(m, d, x).copy())
        out["tau"].append(pin.rnea(m, d, x, xd, xa).copy())
        out["qdd"].append(pin.aba(m, d, x, xd, xt).copy())
        out["Y"].append(pin.computeJointTorqueRegressor(m, d, x, xd, xa).copy())
        out["J"].append(pin.computeFrameJacobian(m, d, x, fid, pin.LOCAL_WORLD_ALIGNED).copy())
        pin.forwardKinematics(m, d, x, xd, np.zeros_like(xd))
        pin.updateFramePlacements(m, d)
        out["Jdot_qd"].append(
            pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED).vector.copy()
        )
        out["p"].append(d.oMf[fid].translation.copy())
        out["R"].append(d.oMf[fid].rotation.copy())
    return {k: np.array(v_) for k, v_ in out.items()}


def relative(ours: np.ndarray, theirs: np.ndarray) -> float:
    return float(np.abs(ours - theirs).max() / np.abs(theirs).max())


@pytest.mark.parametrize("name", ROBOTS)
def test_recursive_forms_agree_with_pinocchio(name):
    robot, forms = setup(name)
    n = robot.desc.n
    assert robot.model.nv == n
    pi = robots.standard_parameters(robot.model)
    np.testing.assert_allclose(forms.nominal, pi, rtol=0, atol=1e-14)
    q, qd, v, a, tau = states(n, 7)

    def ev(output, *args):
        return evaluate_batch(function(name, output), *args)

    ours = {
        "H": ev("H", q, pi),
        "C": ev("C", q, qd, pi),
        "G": ev("G", q, pi)[:, :, 0],
        "tau": ev("tau", q, qd, a, pi)[:, :, 0],
        "qdd": ev("qdd", q, qd, tau, pi)[:, :, 0],
        "Y": ev("Y", q, qd, qd, a),
        "J": ev("J", q),
        "Jdot_qd": ev("Jdot_qd", q, qd)[:, :, 0],
        "p": ev("p", q)[:, :, 0],
        "R": ev("R", q),
    }
    theirs = pinocchio_values(robot, q, qd, v, a, tau)
    assert forms.forward_dynamics["method"] == "LDL^T of H"  # fewer operations at these sizes
    ours["qdd_aba"] = ev("qdd_aba", q, qd, tau, pi)[:, :, 0]  # the other way, written too
    theirs["qdd_aba"] = theirs["qdd"]
    worst = {k: relative(ours[k], theirs[k]) for k in ours}
    # The Slotine-Li regressor with two velocities: Y(q, q', v, a) pi = H a + C(q, q') v + G.
    Y2 = ev("Y", q, qd, v, a)
    rhs = np.einsum("nij,nj->ni", theirs["H"], a) + np.einsum("nij,nj->ni", theirs["C"], v) + theirs["G"]
    worst["Y(v) pi"] = relative(Y2 @ pi, rhs)
    worst["Y pi - rnea"] = relative(ours["Y"] @ pi, theirs["tau"])
    print(
        f"\n{name} vs Pinocchio, worst relative error: " + ", ".join(f"{k} {x:.1e}" for k, x in worst.items())
    )
    assert max(worst.values()) <= TOL, worst


@pytest.mark.parametrize("name", [*ROBOTS, "paper-arm", "general-3dof"])
def test_hdot_minus_2c_is_skew(name):
    robot, forms = setup(name)
    n = robot.desc.n
    H, C = function(name, "H"), function(name, "C")
    qs, qds, pis = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("pi", len(forms.nominal))
    Hx = H(qs, pis)
    Hdot = ca.reshape(ca.jtimes(ca.vec(Hx), qs, qds), n, n)
    N = ca.Function("N", [qs, qds, pis], [Hdot - 2 * C(qs, qds, pis)])
    q, qd, *_ = states(n, 8)
    values = evaluate_batch(N, q[:200], qd[:200], np.asarray(forms.nominal))
    scale = np.abs(values).max()
    assert scale > 1e-3  # N itself is not zero
    sym = np.abs(values + values.transpose(0, 2, 1)).max()
    print(f"\n{name}: max |N + N^T| = {sym:.2e}, max |N| = {scale:.2e}")
    assert sym <= 1e-12 * scale


def potential(robot, q: np.ndarray) -> float:
    return float(pin.computePotentialEnergy(robot.model, robot.data, q))


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_free_motion_conserves_energy(name):
    """RK4 on the recursive forward dynamics with tau = 0; kinetic energy from the recursive H,
    potential from Pinocchio (its gradient, G, is compared above)."""
    robot, forms = setup(name)
    n = robot.desc.n
    fd, H = function(name, "qdd"), function(name, "H")
    pi = np.asarray(forms.nominal)
    zero = np.zeros(n)

    def f(x):
        return np.concatenate([x[n:], np.asarray(fd(x[:n], x[n:], zero, pi)).ravel()])

    def energy(x):
        Hq = np.asarray(H(x[:n], pi))
        return 0.5 * x[n:] @ Hq @ x[n:] + potential(robot, x[:n])

    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)])
    e0, dt = energy(x), 2.5e-4  # RK4's error here shrinks 16-fold per halving of dt: it is truncation
    for _ in range(2000):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    drift = abs(energy(x) - e0)
    kinetic = 0.5 * x[n:] @ np.asarray(H(x[:n], pi)) @ x[n:]
    print(f"\n{name}: energy drift over 0.5 s {drift:.2e} J (kinetic energy now {kinetic:.2f} J)")
    assert kinetic > 0.1  # the arm moved
    assert drift <= 1e-8 * max(1.0, abs(e0))


@pytest.mark.parametrize("name", ["paper-arm", "general-3dof", "planar-2link"])
def test_shipped_descriptions_agree_with_their_pinocchio_twins(name, pinocchio_arm):
    """The named parameterisations too: H, C, G, inverse and forward dynamics at the nominal
    parameters, and Y(q, q', q', q'') pi = rnea."""
    _, forms = setup(name)
    arm = pinocchio_arm(name)
    m, d = arm.model, arm.data
    n = forms.n
    q, qd, v, a, tau = states(n, 9)
    pi = np.asarray(forms.nominal)
    ours = {
        "H": evaluate_batch(function(name, "H"), q, pi),
        "C": evaluate_batch(function(name, "C"), q, qd, pi),
        "G": evaluate_batch(function(name, "G"), q, pi)[:, :, 0],
        "tau": evaluate_batch(function(name, "tau"), q, qd, a, pi)[:, :, 0],
        "qdd": evaluate_batch(function(name, "qdd"), q, qd, tau, pi)[:, :, 0],
    }
    ours["Y pi"] = evaluate_batch(function(name, "Y"), q, qd, qd, a) @ pi
    theirs: dict[str, list] = {k: [] for k in ours}
    for x, xd, xa, xt in zip(q, qd, a, tau):
        H = pin.crba(m, d, x)
        theirs["H"].append(np.triu(H) + np.triu(H, 1).T)
        theirs["C"].append(pin.computeCoriolisMatrix(m, d, x, xd).copy())
        theirs["G"].append(pin.computeGeneralizedGravity(m, d, x).copy())
        theirs["tau"].append(pin.rnea(m, d, x, xd, xa).copy())
        theirs["qdd"].append(pin.aba(m, d, x, xd, xt).copy())
    theirs["Y pi"] = theirs["tau"]
    worst = {k: relative(ours[k], np.array(theirs[k])) for k in ours}
    print(f"\n{name} vs its Pinocchio twin: " + ", ".join(f"{k} {x:.1e}" for k, x in worst.items()))
    assert max(worst.values()) <= TOL, worst
