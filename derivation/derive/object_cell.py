"""Derive a cell (``kind = "cell"``): two real arms carrying one object, in object-space
coordinates (``object_space.py``).

Each arm is derived as a single arm (its recursive forms), placed at its base, and held at its
grasp; its joints at the nominal pose come from its seed by Newton's method. The derivation refuses
what the file alone cannot decide (``describe/cell.py`` decides the rest): a grasp out of reach
from the seed, an arm singular at the nominal pose (its joints are no function of the object's pose
there), and grasps that leave an object motion no arm acts on.

Parameters: arm 1's (ten per body, as its description names them, prefixed by the arm's name),
arm 2's, then the object's ten standard parameters about its frame's origin, in its axes.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from coopgen.objectspace.geometry import quaternion_of

from ..describe.cell import CellArm, CellDescription, load_cell
from ..describe.toml_export import description_to_toml
from ..stages import stage
from .base_parameters import BaseParameters, base_parameters
from .object_arm import arm_blocks
from .object_body import STANDARD
from .object_functions import cell_functions
from .object_ik import FINAL_STEPS, STAGES, STEPS, HeldArm, solve_nominal
from .object_space import Cell
from .system import DESCRIPTION_FILE, DerivedSystem, derive_arm

SINGULAR_RATIO = 1e-6  # smallest / largest singular value of [J rows; posture rows] at the nominal pose
SAMPLE_STATES = 60  # states for the base parameters
SAMPLE_SPREAD = (0.05, 0.2, 0.2)  # m, rad, rad: position, orientation and posture around the nominal


def arm_system(arm: CellArm, derived: dict[str, DerivedSystem]) -> DerivedSystem:
    """The arm's single-arm system: the one derived in this run when it is the same chain."""
    text = description_to_toml(arm.desc, annotate=False)
    for sys_ in derived.values():
        if sys_.forms is not None and sys_.description_files.get(DESCRIPTION_FILE) == text:
            return sys_
    return derive_arm(arm.desc)


def held_arm(desc: CellDescription, i: int, sys_: DerivedSystem) -> HeldArm:
    arm, grasp, obj = desc.arms[i], desc.grasps[i], desc.obj
    blocks = arm_blocks(arm.name, sys_.forms, arm.origin, arm.yaw)
    held = HeldArm(blocks, grasp.kind, grasp.at, grasp.R, list(arm.posture))
    try:
        held.q_nominal = solve_nominal(held, obj.origin, obj.R, arm.seed)
    except ValueError as exc:
        raise desc.fail(
            f"grasps[{i}].at",
            grasp.at.tolist(),
            f"arm {arm.name!r} cannot reach its grasp at the nominal pose (object.nominal) from its "
            f"seed (arms[{i}].seed): {exc}",
        ) from None
    _, _, J = blocks.pose(held.q_nominal)
    K = np.vstack([J[: held.rows], np.eye(arm.n)[arm.posture]])
    s = np.linalg.svd(K, compute_uv=False)
    if s[-1] < SINGULAR_RATIO * s[0]:
        raise desc.fail(
            "object.nominal",
            obj.origin.tolist(),
            f"arm {arm.name!r} is singular at the nominal pose (q = {np.round(held.q_nominal, 6).tolist()}, "
            f"singular values {np.round(s, 9).tolist()} of its grasp rows and posture joints): its "
            "joints are not a function of the object's pose there",
        )
    return held


def check_object_motion(desc: CellDescription, cell: Cell) -> None:
    """Every object motion must meet a grasp: G = [A_1^T A_2^T] of full rank at the nominal pose."""
    cols = []
    for arm in cell.arms:
        r = desc.obj.R @ arm.at
        top = np.hstack([np.eye(3), -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])])
        A = top if arm.kind == "point" else np.vstack([top, np.hstack([np.zeros((3, 3)), np.eye(3)])])
        cols.append(A.T)
    G = np.hstack(cols)
    s = np.linalg.svd(G, compute_uv=False)
    if np.sum(s > 1e-9 * s[0]) < 6:
        raise desc.fail(
            "grasps",
            [f"{a.name}: {g.kind}" for a, g in zip(desc.arms, desc.grasps)],
            "leave an object motion no grasp acts on (two point contacts cannot turn the object about "
            "the line through them): the closed chain has an uncontrolled motion",
        )


def object_parameters(desc: CellDescription) -> list[float]:
    """The object's ten standard parameters about its frame's origin, object axes."""
    m, c, Ic = desc.obj.mass, desc.obj.com, desc.obj.inertia
    Io = Ic + m * (c @ c * np.eye(3) - np.outer(c, c))
    return [m, *(m * c), Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]]


def sample_states(cell: Cell, functions: dict[str, ca.Function], rng: np.random.Generator):
    """A state near the nominal pose where both arms close their grasps, and random rates."""
    dp, dr, ds = SAMPLE_SPREAD
    while True:
        x = cell.x_nominal.copy()
        x[:3] += rng.uniform(-dp, dp, 3)
        x[3:7] += rng.uniform(-dr / 2, dr / 2, 4)
        x[3:7] /= np.linalg.norm(x[3:7])
        x[7:] += rng.uniform(-ds, ds, cell.k)
        if np.max(np.abs(np.array(functions["cell_closure"](x)))) < 1e-10:
            return x, *(rng.uniform(-1, 1, cell.n) for _ in range(3))


def cell_base_parameters(cell: Cell, functions: dict[str, ca.Function]) -> BaseParameters:
    rng = np.random.default_rng(1)
    rows = [
        np.array(functions["cell_regressor"](*sample_states(cell, functions, rng)))
        for _ in range(SAMPLE_STATES)
    ]
    samples = np.vstack(rows)
    base = base_parameters(
        np.linalg.qr(samples, mode="r") if samples.shape[0] > samples.shape[1] else samples
    )
    # The identified relations are exact in theory; remove the round-off of the numerical solves.
    base.K = np.where(np.abs(base.K - np.round(base.K, 9)) < 1e-9, np.round(base.K, 9), base.K)
    return base


def coordinate_names(desc: CellDescription) -> tuple[list[str], list[str]]:
    posture = [f"{a.name}.{a.joint_names[j]}" for a in desc.arms for j in a.posture]
    x = ["x", "y", "z", "qx", "qy", "qz", "qw", *posture]
    xi = ["vx", "vy", "vz", "wx", "wy", "wz", *posture]
    return x, xi


def cell_metadata(desc: CellDescription, cell: Cell, systems: list[DerivedSystem]) -> dict:
    x_names, xi_names = coordinate_names(desc)
    blocks = cell.param_blocks()
    arms = []
    for a, g, held, sys_, block in zip(desc.arms, desc.grasps, cell.arms, systems, blocks):
        arms.append(
            {
                "name": a.name,
                "system": sys_.name,
                "source": a.source,
                "joints": sys_.joints,
                "base_origin": a.origin.tolist(),
                "base_yaw": a.yaw,
                "grasp": {"type": g.kind, "at": g.at.tolist(), "rpy": list(g.rpy)},
                "q_nominal": held.q_nominal.tolist(),
                "posture": [a.joint_names[j] for j in a.posture],
                "params": [block.start, block.stop],
                "urdf": a.package_urdf,
                "tip": getattr(a.desc, "tip_link", ""),
                "locks": dict(getattr(a.desc, "locks", {})),
            }
        )
    obj = desc.obj
    inertia = dict(zip(("xx", "yy", "zz"), np.diag(obj.inertia).tolist()))
    inertia.update(xy=obj.inertia[0, 1], xz=obj.inertia[0, 2], yz=obj.inertia[1, 2])
    return {
        "configuration": x_names,
        "velocity": xi_names,
        "x_nominal": cell.x_nominal.tolist(),
        "n_wrench": cell.n_wrench,
        "arms": arms,
        "object": {
            "mass": obj.mass,
            "com": obj.com.tolist(),
            "inertia": {k: float(v) for k, v in inertia.items()},
            "nominal_origin": obj.origin.tolist(),
            "nominal_rpy": list(obj.rpy),
            "params": [blocks[-1].start, blocks[-1].stop],
        },
        "ik": {"stages": STAGES, "steps": STEPS, "final_steps": FINAL_STEPS},
    }


def derive_cell(path: Path, derived: dict[str, DerivedSystem]) -> DerivedSystem:
    """Derive a cell description (kind = "cell")."""
    desc = load_cell(path)
    systems = [arm_system(a, derived) for a in desc.arms]
    held = [held_arm(desc, i, s) for i, s in enumerate(systems)]
    x_nominal = np.concatenate([desc.obj.origin, quaternion_of(desc.obj.R)])
    x_nominal = np.concatenate([x_nominal, [h.q_nominal[j] for h in held for j in h.posture]])
    cell = Cell(held, x_nominal, desc.gravity)
    check_object_motion(desc, cell)
    with stage("cell functions"):
        functions = cell_functions(cell)
    with stage("base parameters"):
        base = cell_base_parameters(cell, functions)
    names = [f"{a.name}_{p}" for a, s in zip(desc.arms, systems) for p in s.param_names]
    names += [f"object_{p}" for p in STANDARD]
    nominal = [x for s in systems for x in s.param_sets["nominal"]] + object_parameters(desc)
    n = cell.n
    symbols = {k: [sp.Symbol(f"{k}{i + 1}", real=True) for i in range(n)] for k in ("xi", "xd", "v", "a")}
    text = path.read_text(encoding="utf-8")
    files = {DESCRIPTION_FILE: text}
    files.update({f"arm_{a.name}.toml": description_to_toml(a.desc, annotate=False) for a in desc.arms})
    return DerivedSystem(
        name=desc.name,
        kind="cell",
        source=DESCRIPTION_FILE,
        source_sha256=hashlib.sha256(text.encode()).hexdigest(),
        q=symbols["xi"],
        qd=symbols["xd"],
        v=symbols["v"],
        a=symbols["a"],
        pi=[sp.Symbol(f"pi_{k + 1}", real=True) for k in range(len(names))],
        param_names=names,
        param_sets={"nominal": nominal, **desc.param_sets},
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
        extra={"cell": cell_metadata(desc, cell, systems)},
        functions=functions,
        path=path,
        joints=[],
        description_files=files,
        cell=cell,
    )
