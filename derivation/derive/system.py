"""One derived system: the symbolic objects every emitter reads.

A serial arm and a reduced cooperative chain end up in the same shape: joint symbols, a named
parameter vector, H(q, pi), C(q, q', pi), G(q, pi), Y(q, q', v, a) and the tool point's kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp

from coopgen.schema import FORMAT as SCHEMA_FORMAT

from ..describe.arm import ArmDescription
from ..stages import stage
from .base_parameters import BaseParameters, base_parameters, regressor_samples
from .dynamics import christoffel_matrix, standard_dynamics
from .kinematics import chain_kinematics
from .regressor import LinearModel, linear_model, rate_symbols, regressor


@dataclass
class DerivedSystem:
    name: str
    kind: str
    source: str  # description file, relative to the repository root
    source_sha256: str
    q: list[sp.Symbol]
    qd: list[sp.Symbol]
    v: list[sp.Symbol]
    a: list[sp.Symbol]
    pi: list[sp.Symbol]
    param_names: list[str]
    param_sets: dict[str, list[float]]
    linear: LinearModel
    H: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    Y: sp.Matrix
    tool_position: sp.Matrix
    tool_jacobian: sp.Matrix
    tool_jdot_qd: sp.Matrix
    base: BaseParameters
    gravity: float
    extra: dict[str, Any] = field(default_factory=dict)
    # CasADi Functions built directly (cooperative systems): they join the Functions emitted from
    # the sympy fields, and replace them when H is None (a reduction that is not symbolic).
    functions: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None  # the description file (never written into generated files)

    @property
    def n(self) -> int:
        return len(self.q)

    def metadata(self) -> dict[str, Any]:
        names = self.param_names
        return {
            "format": SCHEMA_FORMAT,
            "name": self.name,
            "kind": self.kind,
            "source": self.source,
            "source_sha256": self.source_sha256,
            "n_joints": self.n,
            "gravity": self.gravity,
            "param_names": names,
            "param_sets": self.param_sets,
            "base_parameters": {
                "expressions": self.base.expressions(names),
                "independent": [names[i] for i in self.base.independent],
                "zero_columns": [names[j] for j in self.base.zero_columns],
                "rank": len(self.base.independent),
            },
            **self.extra,
        }


def derive_arm(desc: ArmDescription, source: str) -> DerivedSystem:
    with stage("kinematics"):
        kin = chain_kinematics(desc)
        q = kin.q
        qd, v, a = rate_symbols(desc.n)
        tool = kin.tool_position.subs(desc.quantities)
        J = kin.tool_jacobian.subs(desc.quantities)
        jdot = sum((J.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(*J.shape))
        jdot_qd = jdot * sp.Matrix(qd)
    with stage("dynamics"):
        dyn = standard_dynamics(kin, desc.gravity)
        lin = linear_model(desc, dyn)
        pi = lin.pi_symbols()
        H = lin.H(pi)
        C = christoffel_matrix(H, q, qd)
        G = lin.G(pi)
    with stage("regressor"):
        Y = regressor(lin, qd, v, a)
    with stage("base parameters"):
        base = base_parameters(regressor_samples(Y, [q, qd, v, a]))
    param_sets = {"nominal": lin.nominal, **desc.param_sets}
    extra: dict[str, Any] = {}
    if desc.ik_branch is not None:
        extra["ik_branch"] = {"joint": desc.ik_branch[0], "sign": desc.ik_branch[1]}
    return DerivedSystem(
        name=desc.name,
        kind="arm",
        source=source,
        source_sha256=desc.sha256,
        q=q,
        qd=qd,
        v=v,
        a=a,
        pi=pi,
        param_names=lin.param_names,
        param_sets=param_sets,
        linear=lin,
        H=H,
        C=C,
        G=G,
        Y=Y,
        tool_position=tool,
        tool_jacobian=J,
        tool_jdot_qd=jdot_qd,
        base=base,
        gravity=desc.gravity,
        extra=extra,
        path=desc.path,
    )
