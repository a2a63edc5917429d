"""The C backend against the CasADi backend against the sympy expressions themselves, at 10,000
random states per function and system.

Three evaluations that share only the derivation: the compiled C (sympy CSE, possibly in the
trigonometric normal form, or CasADi's instruction list printed as C), CasADi's SX virtual machine
(the saved Functions, vectorised with Function.map), and numpy on sympy's lambdify of the
DerivedSystem's matrices (inverse and forward dynamics composed from its H, C, G by numpy).
Errors are relative to the size of the reference result at each state (max-norm over the entries).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from conftest import GENERATED, MODELS

import coopgen

STATES = 10_000
TOL = 1e-12
SYSTEMS = sorted(json.loads((GENERATED / "index.json").read_text()))
FUNCTIONS = [
    "H",
    "C",
    "G",
    "Y",
    "inverse_dynamics",
    "forward_dynamics",
    "tool_position",
    "tool_jacobian",
    "tool_jdot_qd",
    "tool_point_jacobian",
    "tool_point_jdot_qd",
]
ARGS = {
    "H": ("q", "pi"),
    "C": ("q", "qd", "pi"),
    "G": ("q", "pi"),
    "Y": ("q", "qd", "v", "a"),
    "inverse_dynamics": ("q", "qd", "a", "pi"),
    "forward_dynamics": ("q", "qd", "tau", "pi"),
    "tool_position": ("q",),
    "tool_jacobian": ("q",),
    "tool_jdot_qd": ("q", "qd"),
    "tool_point_jacobian": ("q",),
    "tool_point_jdot_qd": ("q", "qd"),
    "tool_rotation": ("q",),
}


def _relative(x: np.ndarray, ref: np.ndarray) -> float:
    """Worst over the states of max|x - ref| / max|ref| (both (N, rows, cols))."""
    scale = np.max(np.abs(ref.reshape(len(ref), -1)), axis=1)
    err = np.max(np.abs((x - ref).reshape(len(ref), -1)), axis=1)
    assert np.all(scale > 0), "a reference result is exactly zero: no relative error there"
    return float(np.max(err / scale))


def _states(model: coopgen.Model, rng: np.random.Generator) -> dict[str, np.ndarray]:
    n, N = model.n, STATES
    if model.backend.has("constraint_residual"):
        # an arm that follows by inverse kinematics exists only near the nominal pose: keep the
        # states where its contact closes
        residual = model.backend.casadi_function("constraint_residual")
        q = model.q_nominal + rng.uniform(-0.3, 0.3, (3 * N, n))
        r = np.asarray(residual.map(3 * N)(q.T)).reshape(-1, 3 * N)
        q = q[np.max(np.abs(r), axis=0) < 1e-10][:N]
        assert len(q) == N
    else:
        q = rng.uniform(-np.pi, np.pi, (N, n))
    # convex combinations of physical parameter vectors are physical (H stays positive definite);
    # table4 is the robust law's bound rho, not a parameter vector
    sets = np.array([model.param_sets[k] for k in ("nominal", "table2", "table3") if k in model.param_sets])
    pi = rng.dirichlet(np.ones(len(sets)), N) @ sets * rng.uniform(0.5, 2.0, (N, 1))
    return {
        "q": q,
        "qd": rng.uniform(-2, 2, (N, n)),
        "v": rng.uniform(-2, 2, (N, n)),
        "a": rng.uniform(-5, 5, (N, n)),
        "tau": rng.uniform(-20, 20, (N, n)),
        "pi": pi,
    }


@pytest.fixture(scope="module")
def derived() -> dict[str, object]:
    """The DerivedSystem of every generated system, derived afresh."""
    from coopgen_derive.derive.system import with_lagrangian
    from coopgen_derive.generate import derive, ordered

    out: dict[str, object] = {}
    paths = {p.stem: p for p in MODELS.glob("*.toml")}
    for path in ordered([paths[s] for s in SYSTEMS if s in paths]):
        system = derive(path, out)
        # the Lagrangian oracle too, where it is quick (3 joints): the C and CasADi are printed
        # from the recursive forms, so this compares two derivations
        out[system.name] = with_lagrangian(system) if system.forms is not None and system.n <= 3 else system
    return out


def _lambdified(system, name: str, states: dict[str, np.ndarray]) -> np.ndarray | None:
    """numpy on sympy's lambdify of the system's matrices; None for a system without them."""
    mats = {"H": system.H, "C": system.C, "G": system.G}
    if any(not isinstance(m, sp.MatrixBase) for m in mats.values()):
        return None
    syms = {"q": system.q, "qd": system.qd, "v": system.v, "a": system.a, "pi": system.pi}

    def evaluate(matrix: sp.Matrix, args: tuple[str, ...]) -> np.ndarray:
        f = sp.lambdify([s for a in args for s in syms[a]], list(matrix), "numpy", cse=True)
        cols = [states[a][:, k] for a in args for k in range(states[a].shape[1])]
        entries = [np.broadcast_to(np.asarray(e, dtype=float), (STATES,)) for e in f(*cols)]
        return np.stack(entries, axis=1).reshape(STATES, matrix.rows, matrix.cols)

    qd = states["qd"][:, :, None]
    if name in ("inverse_dynamics", "forward_dynamics"):
        H = evaluate(system.H, ("q", "pi"))
        h = evaluate(system.C, ("q", "qd", "pi")) @ qd + evaluate(system.G, ("q", "pi"))
        if name == "inverse_dynamics":
            return H @ states["a"][:, :, None] + h
        return np.linalg.solve(H, states["tau"][:, :, None] - h)
    matrix = {
        "Y": system.Y,
        "tool_position": system.tool_position,
        "tool_jacobian": system.tool_frame_jacobian,
    }
    matrix |= {"tool_jdot_qd": system.tool_frame_jdot_qd, "tool_point_jacobian": system.tool_jacobian}
    matrix |= {"tool_point_jdot_qd": system.tool_jdot_qd, "tool_rotation": system.tool_rotation, **mats}
    return evaluate(matrix[name], ARGS[name])


def _backward_error(H: np.ndarray, h: np.ndarray, tau: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Per state, how far qdd is from solving H qdd = tau - h, relative to the sizes involved."""
    r = np.einsum("nij,nj->ni", H, qdd) + h[:, :, 0] - tau
    scale = np.max(np.abs(H), axis=(1, 2)) * np.max(np.abs(qdd), axis=1) + np.max(np.abs(tau), axis=1)
    return np.max(np.abs(r), axis=1) / scale


@pytest.mark.parametrize("system", SYSTEMS)
def test_c_casadi_sympy_agree(system, derived, evaluate_many) -> None:
    rng = np.random.default_rng(sum(map(ord, system)))
    cas = coopgen.load_model(system)
    cee = coopgen.load_model(system, backend="c")
    states = _states(cas, rng)
    worst = {}
    for fn in FUNCTIONS:
        args = [states[a] for a in ARGS[fn]]
        ref = evaluate_many(cas, fn, *args)
        call = cee.backend.call
        got = np.stack([call(fn, *[a[i] for a in args]) for i in range(STATES)])
        # the backend returns the contract's shapes (vectors as (k,)), CasADi's map columns
        assert got.size == ref.size and got.shape[:2] == ref.shape[:2], (fn, got.shape, ref.shape)
        got = got.reshape(ref.shape)
        worst[fn] = {"c-casadi": _relative(got, ref)}
        if fn == "forward_dynamics":
            # Two solutions of H qdd = tau - h agree to 1e-12 only if both solve it to round-off:
            # check that each does (both through the Cholesky factor of H).
            H = evaluate_many(cas, "H", states["q"], states["pi"])
            h = evaluate_many(
                cas, "inverse_dynamics", states["q"], states["qd"], 0 * states["a"], states["pi"]
            )
            for k, x in (("C", got), ("CasADi", ref)):
                backward = np.max(_backward_error(H, h, states["tau"], x[:, :, 0]))
                assert backward < 1e-14, f"{system}: {k} forward dynamics: backward error {backward:.1e}"
        lam = _lambdified(derived[system], fn, states)
        if lam is not None:
            worst[fn]["c-sympy"] = _relative(got, lam)
            worst[fn]["casadi-sympy"] = _relative(ref, lam)
    print(f"\n{system}: worst relative differences over {STATES} states")
    for fn, errs in worst.items():
        print(f"  {fn:18s} " + "  ".join(f"{k} {v:.1e}" for k, v in errs.items()))
    bad = {fn: errs for fn, errs in worst.items() if max(errs.values()) > TOL}
    assert not bad, f"{system}: relative differences above {TOL}: {bad}"
    if isinstance(derived[system].H, sp.MatrixBase):
        assert all(len(errs) == 3 for errs in worst.values())


@pytest.mark.parametrize("system", SYSTEMS)
def test_tool_pose_agrees_and_its_rotation_is_orthonormal(system, derived) -> None:
    """tool_pose on both backends against sympy's rotation; R is a rotation; p is tool_position."""
    rng = np.random.default_rng(sum(map(ord, system)) + 1)
    cas = coopgen.load_model(system)
    cee = coopgen.load_model(system, backend="c")
    states = _states(cas, rng)
    ref = _lambdified(derived[system], "tool_rotation", states)
    for k in range(0, STATES, 20):
        x = states["q"][k]
        p_a, R_a = cas.tool_pose(x)
        p_c, R_c = cee.tool_pose(x)
        assert np.array_equal(p_a, cas.tool_position(x))
        assert np.abs(R_a - R_c).max() <= TOL and np.abs(p_a - p_c).max() <= TOL * max(1.0, np.abs(p_a).max())
        if ref is not None:
            assert np.abs(R_a - ref[k]).max() <= TOL
        assert np.allclose(R_a @ R_a.T, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(R_a), 1.0)
