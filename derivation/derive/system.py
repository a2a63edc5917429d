"""One derived system: the symbolic objects every emitter reads.

A serial arm and a reduced cooperative chain end up in the same shape: joint symbols, a named
parameter vector, H(q, pi), C(q, q', pi), G(q, pi), Y(q, q', v, a) and the tool point's kinematics.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp

from coopgen.schema import FORMAT as SCHEMA_FORMAT

from ..describe.arm import ArmDescription
from ..describe.toml_export import description_to_toml
from ..stages import stage
from .base_parameters import BaseParameters, base_parameters, regressor_samples
from .dynamics import christoffel_matrix, standard_dynamics
from .kinematics import chain_kinematics
from .regressor import LinearModel, linear_model, rate_symbols, regressor


@dataclass
class DerivedSystem:
    name: str
    kind: str
    source: str  # the description as generated files name it (the normalised copy in the folder)
    source_sha256: str  # the sha256 of that copy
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
    tool_position: sp.Matrix  # the tool frame's origin, 3
    tool_jacobian: sp.Matrix  # of the tool point, 3 x n
    tool_jdot_qd: sp.Matrix  # of the tool point, 3
    tool_rotation: sp.Matrix  # base <- tool frame, 3 x 3
    tool_frame_jacobian: sp.Matrix  # [v; w] of the tool frame in the base frame, 6 x n
    tool_frame_jdot_qd: sp.Matrix  # J'(q, q') q' of the frame Jacobian, 6
    base: BaseParameters
    gravity: float
    extra: dict[str, Any] = field(default_factory=dict)
    # CasADi Functions built directly (cooperative systems): they join the Functions emitted from
    # the sympy fields, and replace them when H is None (a reduction that is not symbolic).
    functions: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None  # the description file (never written into generated files)
    joints: list[dict[str, Any]] = field(default_factory=list)  # name, type, limits per joint
    # Files written into the system's folder: the normalised description (and, for a cooperative
    # system, the arm descriptions it names), so that the folder is complete on its own.
    description_files: dict[str, str] = field(default_factory=dict)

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
            "joints": self.joints,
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


DESCRIPTION_FILE = "description.toml"


def joint_info(desc: ArmDescription) -> list[dict[str, Any]]:
    """Each joint's name, kind and limits (None where the description gives none)."""
    out = []
    for link in desc.links:
        lim = link.limits
        out.append(
            {
                "name": link.joint_name or link.name,
                "type": link.joint_type,
                "lower": None if lim is None else lim.lower,
                "upper": None if lim is None else lim.upper,
                "velocity": None if lim is None else lim.velocity,
                "effort": None if lim is None else lim.effort,
            }
        )
    return out


def _rates_of(J: sp.Matrix, q: list[sp.Symbol], qd: list[sp.Symbol]) -> sp.Matrix:
    """J'(q, q') q' of a Jacobian J(q)."""
    jdot = sum((J.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(*J.shape))
    return jdot * sp.Matrix(qd)


def derive_arm(desc: ArmDescription, source: str = DESCRIPTION_FILE) -> DerivedSystem:
    """One arm's dynamics, regressor and tool kinematics. ``source`` is how generated files name
    the description: by default the normalised copy written beside them (``description.toml``),
    so that an imported URDF and the TOML written from it generate the same bytes."""
    text = description_to_toml(desc, annotate=False)
    with stage("kinematics"):
        kin = chain_kinematics(desc)
        q = kin.q
        qd, v, a = rate_symbols(desc.n)
        values = desc.quantities
        tool = kin.tool_position.subs(values)
        J = kin.tool_jacobian.subs(values)
        frame = kin.tool_geometric_jacobian.subs(values)
        rotation = kin.tool_rotation.subs(values)
        jdot_qd, frame_jdot_qd = _rates_of(J, q, qd), _rates_of(frame, q, qd)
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
        source_sha256=hashlib.sha256(text.encode()).hexdigest(),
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
        tool_rotation=rotation,
        tool_frame_jacobian=frame,
        tool_frame_jdot_qd=frame_jdot_qd,
        base=base,
        gravity=desc.gravity,
        extra=extra,
        path=desc.path,
        joints=joint_info(desc),
        description_files={DESCRIPTION_FILE: text},
    )
