"""The C API refuses bad input: a NaN or an infinity in any input returns -k (k = the argument's
position) and leaves every output exactly as it was; so do the invalid gains of the controller
steps and a singular H(q) in forward dynamics. The Python side turns the codes into ValueErrors
that name the argument."""

from __future__ import annotations

import ctypes
import json

import numpy as np
import pytest
from conftest import GENERATED

import coopgen
from coopgen.backends.c import c_functions, is_run

SYSTEMS = sorted(json.loads((GENERATED / "index.json").read_text()))
SENTINEL = 123.456
ADAPTIVE = [("q", "n"), ("qd", "n"), ("q_des", "n"), ("qd_des", "n"), ("qdd_des", "n"), ("pi_hat", "p")]
ADAPTIVE += [("lambda", "n"), ("kd", "n"), ("kpi", "p"), ("pi_lo", "p"), ("pi_hi", "p")]
ROBUST = [("q", "n"), ("qd", "n"), ("q_des", "n"), ("qd_des", "n"), ("qdd_des", "n"), ("pi0", "p")]
ROBUST += [("rho", "p"), ("eps", "p"), ("lambda", "n"), ("kd", "n")]


class Api:
    """Raw calls into one system's compiled library: every argument a numpy array (or None)."""

    def __init__(self, system: str):
        self.model = coopgen.load_model(system, backend="c")
        self.lib = self.model.backend.lib
        self.prefix = self.model.backend.prefix
        n, p = self.model.n, self.model.n_params
        self.size = {"n": n, "p": p, "nn": n * n, "np": n * p, "3": 3, "3n": 3 * n}
        self.sizes = self.model.sizes

    def call(self, name: str, *args) -> int:
        f = getattr(self.lib, f"{self.prefix}_{name}")
        f.restype = ctypes.c_int
        cargs = [
            None if a is None else ctypes.c_void_p(a.ctypes.data) if isinstance(a, np.ndarray) else a
            for a in args
        ]
        return f(*cargs)

    def length(self, size: str | int) -> int:
        return size if isinstance(size, int) else self.size[size]

    def valid(self, spec: list[tuple[str, str | int]], rng: np.random.Generator) -> list[np.ndarray]:
        out = []
        for name, size in spec:
            if name in ("kpi", "rho", "eps", "pi_hi"):
                out.append(rng.uniform(0.5, 2.0, self.length(size)))
            elif name == "pi_lo":
                out.append(rng.uniform(-2.0, -0.5, self.length(size)))
            elif name in ("pi", "pi_hat", "pi0"):
                out.append(self.model.param_sets["nominal"] * rng.uniform(0.8, 1.2))
            elif name == "q" and self.model.kind == "cooperative":
                out.append(self.model.q_nominal.copy())
            else:
                out.append(rng.uniform(-1, 1, self.length(size)))
        return out


@pytest.fixture(scope="module", params=SYSTEMS)
def api(request) -> Api:
    return Api(request.param)


def _entries(api: Api) -> list[tuple[str, list[tuple[str, int]], list[tuple[str, int]], list]]:
    """(C name, inputs, outputs, extra scalar arguments after the inputs), from the contract and
    the controllers' steps; flags (the robust law's norm_bound) both ways. (The whole-run
    simulators' refusals are tested in test_c_simulate.py.)"""
    out = []
    for spec, table in c_functions(api.model.info).values():
        if is_run(spec, table):
            continue
        args = spec.args(table)
        length = {a.name: int(np.prod(a.size(api.sizes))) for a in args}
        ins = [(a.name, length[a.name]) for a in args if a.name in spec.inputs and not a.flag]
        outs = [(a.name, length[a.name]) for a in args if a.name in spec.outputs]
        flags = [a for a in args if a.flag]
        for value in (0, 1) if flags else (None,):
            out.append((spec.c_name, ins, outs, [] if value is None else [ctypes.c_int(value)]))
    return out


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_input_returns_its_position_and_writes_nothing(api, value) -> None:
    rng = np.random.default_rng(7)
    checked = 0
    for name, ins, outs, extra in _entries(api):
        outputs = [np.full(api.length(s), SENTINEL) for _, s in outs]
        good = api.valid(ins, rng)
        assert api.call(name, *good, *extra, *outputs) == 0, name
        assert all(not np.any(o == SENTINEL) for o in outputs), f"{name} wrote no result"
        for k, (arg, _) in enumerate(ins):
            args = [a.copy() for a in good]
            args[k][rng.integers(len(args[k]))] = value
            outputs = [np.full(api.length(s), SENTINEL) for _, s in outs]
            code = api.call(name, *args, *extra, *outputs)
            assert code == -(k + 1), f"{name}: {value} in {arg} (argument {k + 1}) returned {code}"
            assert all(np.all(o == SENTINEL) for o in outputs), (
                f"{name}: wrote output despite {value} in {arg}"
            )
            checked += 1
    assert checked == sum(len(ins) for _, ins, _, _ in _entries(api))


def test_singular_mass_matrix_and_invalid_gains_are_refused(api) -> None:
    rng = np.random.default_rng(8)
    n, p = api.model.n, api.model.n_params
    q, qd, tau = api.valid([("q", "n"), ("qd", "n"), ("tau", "n")], rng)
    qdd = np.full(n, SENTINEL)
    assert api.call("forward_dynamics", q, qd, tau, np.zeros(p), qdd) == -100  # pi = 0: H = 0
    assert np.all(qdd == SENTINEL)

    args = api.valid(ADAPTIVE, rng)
    out = [np.full(n, SENTINEL), np.full(p, SENTINEL)]
    kpi = args[8].copy()
    kpi[p // 2] = 0.0
    assert api.call("adaptive_step", *args[:8], kpi, *args[9:], *out) == -9
    assert api.call("adaptive_step", *args[:9], None, args[10], *out) == -10
    assert api.call("adaptive_step", *args[:9], args[9], None, *out) == -11
    assert all(np.all(o == SENTINEL) for o in out)
    assert api.call("adaptive_step", *args[:9], None, None, *out) == 0  # no projection

    args = api.valid(ROBUST, rng)
    out = [np.full(n, SENTINEL), np.full(p, SENTINEL)]
    for k, bad in ((6, -0.1), (7, 0.0), (7, -1.0)):  # rho < 0, eps <= 0
        broken = [a.copy() for a in args]
        broken[k][0] = bad
        for norm_bound in (0, 1):
            assert api.call("robust_step", *broken, ctypes.c_int(norm_bound), *out) == -(k + 1)
    assert all(np.all(o == SENTINEL) for o in out)
    tau_only = np.full(n, SENTINEL)
    assert api.call("robust_step", *args, ctypes.c_int(0), tau_only, None) == 0  # u may be NULL
    assert not np.any(tau_only == SENTINEL)


def test_python_side_names_the_argument(api) -> None:
    n, p = api.model.n, api.model.n_params
    q = np.zeros(n)
    q[1] = np.nan
    with pytest.raises(ValueError, match=r"H: argument 'q' is invalid"):
        api.model.backend.call("H", q, api.model.param_sets["nominal"])
    singular = r"forward_dynamics: H\(q\) is not positive definite .*\(C error -100\)"
    with pytest.raises(ValueError, match=singular):
        api.model.backend.call("forward_dynamics", np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(p))
    with pytest.raises(ValueError, match=r"H: argument 'q' has \d entries, expected"):
        api.model.backend.call("H", np.zeros(2 if n != 2 else 3), api.model.param_sets["nominal"])
    with pytest.raises(ValueError, match="q: contains a non-finite value"):
        api.model.H(q)  # the Model validates before the backend
