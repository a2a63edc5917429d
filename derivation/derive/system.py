"""One derived system: the symbolic objects every emitter reads.

A serial arm and a reduced cooperative chain end up in the same shape: joint symbols, a named
parameter vector, H(q, pi), C(q, q', pi), G(q, pi), Y(q, q', v, a) and the tool point's kinematics.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp

from coopgen.schema import FORMAT as SCHEMA_FORMAT

from ..describe.arm import ArmDescription
from ..describe.toml_export import description_to_toml
from ..stages import stage
from .base_parameters import BaseParameters
from .dynamics import christoffel_matrix, standard_dynamics
from .kinematics import chain_kinematics, joint_symbols
from .recursive import RecursiveForms, recursive_forms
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
    # The Lagrangian forms (sympy; the oracle, and what a cooperative reduction and the errata read).
    # An arm derived for emission alone leaves them None and carries its recursive forms.
    linear: LinearModel | None
    H: sp.Matrix | None
    C: sp.Matrix | None
    G: sp.Matrix | None
    Y: sp.Matrix | None
    tool_position: sp.Matrix | None  # the tool frame's origin, 3
    tool_jacobian: sp.Matrix | None  # of the tool point, 3 x n
    tool_jdot_qd: sp.Matrix | None  # of the tool point, 3
    tool_rotation: sp.Matrix | None  # base <- tool frame, 3 x 3
    tool_frame_jacobian: sp.Matrix | None  # [v; w] of the tool frame in the base frame, 6 x n
    tool_frame_jdot_qd: sp.Matrix | None  # J'(q, q') q' of the frame Jacobian, 6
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
    forms: RecursiveForms | None = None  # the recursive forms emission prints (arms)
    description: ArmDescription | None = None  # an arm's parsed description
    cell: Any = None  # a cell's reduction (object_space.Cell): its C prints from it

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


def derive_arm(
    desc: ArmDescription, source: str = DESCRIPTION_FILE, lagrangian: bool = False
) -> DerivedSystem:
    """One arm's dynamics, regressor and tool kinematics. What is emitted comes from the recursive
    forms (``recursive.py``: Newton-Euler, CRBA, the two-velocity regressor on one tape); with
    ``lagrangian`` the sympy Lagrangian forms, the oracle, are derived too (a cooperative system's
    reduction and the paper's errata need them; see :func:`with_lagrangian`). ``source`` is how
    generated files name the description: by default the normalised copy written beside them
    (``description.toml``), so that an imported URDF and the TOML written from it generate the
    same bytes."""
    text = description_to_toml(desc, annotate=False)
    with stage("recursive forms"):
        forms = recursive_forms(desc)
    with stage("base parameters"):
        base = forms.base_parameters()
    qd, v, a = rate_symbols(desc.n)
    extra: dict[str, Any] = {}
    if desc.ik_branch is not None:
        extra["ik_branch"] = {"joint": desc.ik_branch[0], "sign": desc.ik_branch[1]}
    sys_ = DerivedSystem(
        name=desc.name,
        kind="arm",
        source=source,
        source_sha256=hashlib.sha256(text.encode()).hexdigest(),
        q=joint_symbols(desc.n),
        qd=qd,
        v=v,
        a=a,
        pi=[sp.Symbol(f"pi_{k + 1}", real=True) for k in range(len(forms.param_names))],
        param_names=list(forms.param_names),
        param_sets={"nominal": list(forms.nominal), **desc.param_sets},
        linear=None,
        H=None,
        C=None,
        G=None,
        Y=None,
        tool_position=None,
        tool_jacobian=None,
        tool_jdot_qd=None,
        tool_rotation=None,
        tool_frame_jacobian=None,
        tool_frame_jdot_qd=None,
        base=base,
        gravity=desc.gravity,
        extra=extra,
        path=desc.path,
        joints=joint_info(desc),
        description_files={DESCRIPTION_FILE: text},
        forms=forms,
        description=desc,
    )
    return with_lagrangian(sys_) if lagrangian else sys_


def with_lagrangian(sys_: DerivedSystem) -> DerivedSystem:
    """``sys_`` (an arm) with its Lagrangian forms: H from the kinetic energy, the Christoffel C, G
    from the potential, the regressor by columns, the tool kinematics by differentiation."""
    if sys_.H is not None:
        return sys_
    desc = sys_.description
    assert desc is not None, "only an arm's system can gain its Lagrangian forms"
    with stage("kinematics"):
        kin = chain_kinematics(desc, sys_.q)
        q, qd, v, a = sys_.q, sys_.qd, sys_.v, sys_.a
        values = desc.quantities
        J = kin.tool_jacobian.subs(values)
        frame = kin.tool_geometric_jacobian.subs(values)
    with stage("dynamics"):
        lin = linear_model(desc, standard_dynamics(kin, desc.gravity))
        pi = lin.pi_symbols()
        H = lin.H(pi)
    with stage("regressor"):
        Y = regressor(lin, qd, v, a)
    return dataclasses.replace(
        sys_,
        pi=pi,
        linear=lin,
        H=H,
        C=christoffel_matrix(H, q, qd),
        G=lin.G(pi),
        Y=Y,
        tool_position=kin.tool_position.subs(values),
        tool_jacobian=J,
        tool_jdot_qd=_rates_of(J, q, qd),
        tool_rotation=kin.tool_rotation.subs(values),
        tool_frame_jacobian=frame,
        tool_frame_jdot_qd=_rates_of(frame, q, qd),
    )
