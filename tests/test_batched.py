"""Stacked calls of every contract function, and the C backend's call path from Python.

A stack of N inputs gives what N single calls give, bit for bit, on both backends and on every
system; one values are shared by the rows; shapes follow numpy's reading ((N, k) is a stack, (k,)
and (k, 1) one value); a bad row is named. The C backend's calls go through the compiled extension
and give the bits of the ctypes call; where the extension cannot answer, the checked path raises
what the CasADi backend raises."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import GENERATED

import coopgen
from coopgen.contract import ARGS, FUNCTIONS
from coopgen.errors import NOT_POSITIVE_DEFINITE, EvaluationError, InputError

SYSTEMS = sorted(json.loads((GENERATED / "index.json").read_text()))
ROWS = 64
MODEL_FUNCTIONS = [f for f, spec in FUNCTIONS.items() if spec.kinds == ("arm", "cooperative")]


@pytest.fixture(scope="module", params=SYSTEMS)
def models(request):
    return {b: coopgen.load_model(request.param, backend=b) for b in ("casadi", "c")}


def _inputs(model, name: str, rng: np.random.Generator, rows: int) -> list[np.ndarray]:
    out = []
    for arg in FUNCTIONS[name].inputs:
        k = ARGS[arg].size(model.sizes)[0]
        if arg == "q":
            spread = 0.05 if model.is_cooperative else 2.0
            out.append(model.q_nominal + rng.uniform(-spread, spread, (rows, k)))
        elif arg == "pi":
            out.append(model.param_sets["nominal"] * rng.uniform(0.9, 1.1, (rows, k)))
        else:
            out.append(rng.uniform(-1.0, 1.0, (rows, k)))
    return out


def _outputs(result) -> list[np.ndarray]:
    """Every output of a call: tool_pose gives (p, R), the other functions one array."""
    return list(result) if isinstance(result, tuple) else [result]


def _looped(f, rows: list[list[np.ndarray]]) -> list[np.ndarray]:
    per_row = [_outputs(f(*row)) for row in rows]
    return [np.array([r[i] for r in per_row]) for i in range(len(per_row[0]))]


@pytest.mark.parametrize("backend", ["casadi", "c"])
def test_stacked_calls_equal_looped_calls_bit_for_bit(models, backend):
    model = models[backend]
    rng = np.random.default_rng(5)
    for name in MODEL_FUNCTIONS:
        f = getattr(model, name)
        args = _inputs(model, name, rng, ROWS)
        stacked = _outputs(f(*args))
        looped = _looped(f, [[a[i] for a in args] for i in range(ROWS)])
        for out, s, lo in zip(FUNCTIONS[name].outputs, stacked, looped, strict=True):
            assert s.shape == (ROWS, *ARGS[out].size(model.sizes)), (name, out)
            assert np.array_equal(s, lo), (name, out)
        if len(args) > 1:  # a value given once is shared by every row: here the first argument
            looped = _looped(f, [[args[0][3], *[a[i] for a in args[1:]]] for i in range(ROWS)])
            for s, lo in zip(_outputs(f(args[0][3], *args[1:])), looped, strict=True):
                assert np.array_equal(s, lo), name


def test_both_backends_agree_on_stacks(models):
    rng = np.random.default_rng(6)
    for name in MODEL_FUNCTIONS:
        args = _inputs(models["c"], name, rng, ROWS)
        outs = (_outputs(getattr(models[k], name)(*args)) for k in ("c", "casadi"))
        for a, b in zip(*outs, strict=True):
            assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(b).max())), name


def test_shapes_of_one_value_and_of_stacks(models):
    model = models["c"]
    q = model.q_nominal
    assert model.H(q).shape == (model.n, model.n)
    assert model.H(q[:, None]).shape == (model.n, model.n)  # a column is one value
    assert model.H(q[None, :]).shape == (1, model.n, model.n)  # (1, n) is a stack of one
    assert model.H(np.zeros((0, model.n))).shape == (0, model.n, model.n)
    assert model.H(q.tolist()).shape == (model.n, model.n)  # lists are read as arrays
    pis = np.stack([model.param_sets["nominal"]] * 3)
    assert np.array_equal(model.H(q, pis), np.stack([model.H(q)] * 3))  # a stack of parameters


@pytest.mark.parametrize("backend", ["casadi", "c"])
def test_a_bad_row_is_named(models, backend):
    model = models[backend]
    q = np.tile(model.q_nominal, (5, 1))
    bad = q.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InputError, match=r"q: row 3 of the stack contains a non-finite value"):
        model.G(bad)
    with pytest.raises(InputError, match=r"q, qd: stacks of different lengths \(q has 5, qd has 4 rows\)"):
        model.C(q, np.zeros((4, model.n)))
    with pytest.raises(InputError, match=r"q: expected shape"):
        model.H(np.zeros((5, model.n + 1)))
    pis = np.tile(model.param_sets["nominal"], (5, 1))
    pis[2] = 0.0  # no mass: H = 0 is not positive definite
    with pytest.raises(EvaluationError, match="row 2"):
        model.forward_dynamics(q, np.zeros((5, model.n)), np.zeros(model.n), pis)


def test_a_failing_row_has_its_single_calls_message_on_both_backends():
    """A stack whose row k fails says "row k: " and then what the single call of row k says: the
    reason (here an H that is not positive definite, which CasADi's map only shows as NaN) and the
    values, the same words on both backends."""
    models = {b: coopgen.load_model("paper-arm", backend=b) for b in ("casadi", "c")}
    pi = models["casadi"].param_sets["nominal"] * np.array([1, 1, 1, 1.5, 0.5, 1, 1, 1])
    q, qd, tau = np.zeros(3), np.zeros(3), np.zeros((3, 3))
    said = []
    for backend in ("casadi", "c"):
        model = models[backend]
        with pytest.raises(EvaluationError) as single:
            model.forward_dynamics(q, qd, tau[0], pi)
        with pytest.raises(EvaluationError) as stacked:
            model.forward_dynamics(q, qd, tau, pi)
        assert str(stacked.value) == f"row 0: {single.value}"
        assert stacked.value.reason == NOT_POSITIVE_DEFINITE
        said.append(str(stacked.value))
    assert said[0] == said[1]
    # the C backend's own stacked call raises the failing row's C error, unwrapped: Model alone says "row k"
    with pytest.raises(EvaluationError, match=r"^forward_dynamics: H\(q\) is not positive definite") as raw:
        models["c"].backend.call_stacked("forward_dynamics", 3, [q, qd, tau, pi], [False, False, True, False])
    assert raw.value.reason == NOT_POSITIVE_DEFINITE


def test_a_stacked_configuration_outside_the_closed_chain_is_named():
    facing = coopgen.load_model("facing", backend="c")
    q = np.tile(facing.q_nominal, (4, 1))
    q[2] += [0.0, 0.6, -0.6]
    for model in (facing, coopgen.load_model("facing")):
        with pytest.raises(EvaluationError, match="row 2: .*cannot keep their contacts"):
            model.H(q)
        assert model.tool_position(q).shape == (4, 3)  # the kinematics of arm 1 need no closure


@pytest.mark.parametrize(
    "call",
    [
        lambda m: m.H([0.1, np.nan, 0.2][: m.n] + [0.0] * (m.n - 3)),
        lambda m: m.Y(np.zeros(m.n), np.zeros(m.n), np.zeros(m.n + 1), np.zeros(m.n)),
        lambda m: m.G("abc"),
        lambda m: m.forward_dynamics(m.q_nominal, np.zeros(m.n), np.zeros(m.n), np.zeros(m.n_params)),
        lambda m: m.inverse_dynamics(m.q_nominal, np.zeros(m.n), [np.inf] * m.n),
    ],
)
def test_the_fast_path_refuses_what_the_checked_path_refuses(models, call):
    errors = []
    for backend in ("casadi", "c"):
        with pytest.raises(ValueError) as info:
            call(models[backend])
        errors.append(info.value)
    assert type(errors[0]) is type(errors[1])
    if isinstance(errors[0], InputError):
        assert str(errors[0]) == str(errors[1])


def test_c_calls_give_the_bits_of_the_ctypes_call(models):
    model = models["c"]
    assert model._fast, model.backend.fast_error  # the extension is built here
    rng = np.random.default_rng(7)
    for name in MODEL_FUNCTIONS:
        args = [a[0] for a in _inputs(model, name, rng, 1)]
        direct = model.backend.call_all(name, *args)
        for a, b in zip(_outputs(getattr(model, name)(*args)), direct, strict=True):
            assert np.array_equal(a, b), name


def test_without_the_extension_the_same_numbers(models, monkeypatch):
    model = models["c"]
    rng = np.random.default_rng(8)
    for name in MODEL_FUNCTIONS:
        args = _inputs(model, name, rng, 9)
        fast = _outputs(getattr(model, name)(*args))
        monkeypatch.setattr(model, "_fast", {})
        for a, b in zip(_outputs(getattr(model, name)(*args)), fast, strict=True):
            assert np.array_equal(a, b), name
        monkeypatch.undo()


def test_c_calls_from_threads_do_not_interfere(models):
    model = models["c"]
    rng = np.random.default_rng(3)
    qs = model.q_nominal + rng.uniform(-0.05, 0.05, (400, model.n))
    serial = [model.Y(q, q, -q, 2 * q) for q in qs]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda q: model.Y(q, q, -q, 2 * q), qs))
        stacked = list(pool.map(lambda k: model.Y(qs[k::4], qs[k::4], -qs[k::4], 2 * qs[k::4]), range(4)))
    assert all(np.array_equal(a, b) for a, b in zip(serial, threaded))
    assert all(np.array_equal(stacked[k], np.array(serial[k::4])) for k in range(4))
