"""Two arms from their URDFs rigidly holding one box, as one MuJoCo model: each arm is the plant of
:func:`arm_spec_from_urdf` attached at its base pose under a name prefix, the box is a free body,
and each arm's tool frame is welded to the box at its grasp pose.

The welds are MuJoCo equality constraints between two sites: ``<prefix>tool`` at the origin of the
arm's tool link and ``grasp_<k>`` in the box at the grasp pose (the pose of arm k's tool frame in
the box frame). MuJoCo's constraints are soft; the defaults below make them as stiff as MuJoCo
admits at the time step: impedance 0.9999 (its upper bound) everywhere, and a critically damped
reference of time constant 2 dt (the smallest that the "refsafe" rule keeps).

Sign convention of a weld's constraint force f (its six rows of ``data.efc_force``, MuJoCo's
convention): the translational residual is p_tool - p_grasp with Jacobian J_tool - J_grasp, the
rotational one the vector part of q_grasp^-1 q_tool, and the generalized force is J^T f. So the box
receives the force -f[:3] (world axes) at the grasp point and, while the weld holds, the moment
-s/2 R_grasp f[3:] (s = sign of q_tool . q_grasp: the quaternions may lie in opposite hemispheres).
:func:`weld_wrench` reads the wrench exactly instead, as the box's columns of J^T f.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .mujoco_urdf import arm_spec_from_urdf, import_mujoco, moving_joint_names, set_plant_options

if TYPE_CHECKING:
    import mujoco

Array = NDArray[np.float64]

MAX_IMPEDANCE = 0.9999  # mjMAXIMP
WELD_SOLIMP = (MAX_IMPEDANCE, MAX_IMPEDANCE, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class BoxBody:
    """The held object: mass (kg), edge lengths (m: its display geom, and its inertia when none is
    given), centre of mass (box frame) and inertia about the centre of mass (box axes)."""

    mass: float
    size: tuple[float, float, float]
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[tuple[float, float, float], ...] | None = None  # default: solid box of `size`

    def inertia_matrix(self) -> Array:
        if self.inertia is not None:
            return np.asarray(self.inertia, dtype=float)
        a, b, c = self.size
        return self.mass / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True)
class TwoArmCell:
    """The compiled cell and the names to find its parts with. ``arm_joints[k]`` are arm k's
    moving joints in MuJoCo's order, named ``prefixes[k] + <URDF joint name>``; the motors carry the
    same names."""

    model: Any  # mujoco.MjModel
    mjcf: str
    prefixes: tuple[str, str]
    arm_joints: tuple[tuple[str, ...], tuple[str, ...]]
    tool_sites: tuple[str, str]
    grasp_sites: tuple[str, str]
    welds: tuple[str, str]
    box_body: str = "box"
    box_joint: str = "box_free"

    @property
    def joints(self) -> tuple[str, ...]:
        """Both arms' joints, arm 0 first: the order of a stacked joint vector (q_0, q_1)."""
        return self.arm_joints[0] + self.arm_joints[1]


def pose_matrix(pose: ArrayLike, name: str) -> Array:
    arr = np.asarray(pose, dtype=float)
    if arr.shape != (4, 4) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected a finite 4x4 homogeneous pose, got shape {arr.shape}")
    R = arr[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: the rotation block is not a rotation matrix")
    return arr


def pos_quat(pose: Array) -> tuple[Array, Array]:
    mujoco = import_mujoco()
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(pose[:3, :3]).reshape(-1))
    return pose[:3, 3].copy(), quat


def add_box(spec: mujoco.MjSpec, box: BoxBody, box_pose: Array, grasps: Sequence[Array]) -> None:
    mujoco = import_mujoco()
    if not (box.mass > 0 and np.isfinite(box.mass)):
        raise ValueError(f"box.mass: expected a positive mass, got {box.mass!r}")
    inertia = box.inertia_matrix()
    if inertia.shape != (3, 3) or np.abs(inertia - inertia.T).max() > 1e-12 * np.abs(inertia).max():
        raise ValueError(f"box.inertia: expected a symmetric 3x3 matrix, got {inertia.tolist()}")
    pos, quat = pos_quat(box_pose)
    body = spec.worldbody.add_body(name="box", pos=pos, quat=quat)
    body.add_freejoint(name="box_free")
    body.explicitinertial = True
    body.mass = float(box.mass)
    body.ipos = np.asarray(box.com, dtype=float)
    body.fullinertia = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, size=np.asarray(box.size, dtype=float) / 2, contype=0, conaffinity=0
    )
    for k, grasp in enumerate(grasps):
        gpos, gquat = pos_quat(grasp)
        body.add_site(name=f"grasp_{k}", pos=gpos, quat=gquat)


def add_arm(
    spec: mujoco.MjSpec,
    urdf: str | Path,
    prefix: str,
    base: Array,
    tool: str,
    locks: Any,
    dt: float,
    gravity: Sequence[float],
) -> None:
    # the arm's options equal the cell's: attaching a spec with other options warns of a conflict
    arm = arm_spec_from_urdf(urdf, locks, dt=dt, gravity=gravity)
    link = arm.body(tool)
    if link is None:
        raise ValueError(f"{urdf}: tool_frames: no link named {tool!r}")
    link.add_site(name="tool")
    pos, quat = pos_quat(base)
    spec.attach(arm, prefix=prefix, frame=spec.worldbody.add_frame(pos=pos, quat=quat))


def build_cell_spec(
    urdfs: Sequence[str | Path],
    base_poses: Sequence[Array],
    box: BoxBody,
    grasps: Sequence[Array],
    box_pose: Array,
    locks: Sequence[Mapping[str, float] | None],
    tool_frames: Sequence[str],
    prefixes: Sequence[str],
    dt: float,
    gravity: Sequence[float],
    solref: Sequence[float],
    solimp: Sequence[float],
) -> mujoco.MjSpec:
    mujoco = import_mujoco()
    spec = mujoco.MjSpec()
    spec.modelname = "two_arm_cell"
    # the arms' elements keep the compiler settings of their URDF import; these are for the box
    spec.compiler.balanceinertia = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.degree = False
    set_plant_options(spec, dt, gravity)
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE  # efc_J as a plain (nefc, nv) array
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.tolerance = 1e-14
    spec.option.iterations = 100
    for k in range(2):
        add_arm(spec, urdfs[k], prefixes[k], base_poses[k], tool_frames[k], locks[k], dt, gravity)
    add_box(spec, box, box_pose, grasps)
    for k in range(2):
        spec.add_equality(
            name=f"weld_{k}",
            type=mujoco.mjtEq.mjEQ_WELD,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            name1=f"{prefixes[k]}tool",
            name2=f"grasp_{k}",
            solref=np.asarray(solref, dtype=float),
            solimp=np.asarray(solimp, dtype=float),
        )
    return spec


def two_arm_cell(
    urdf_a: str | Path,
    urdf_b: str | Path,
    base_poses: Sequence[ArrayLike],
    box: BoxBody,
    grasps: Sequence[ArrayLike],
    *,
    box_pose: ArrayLike | None = None,
    locks: Sequence[Mapping[str, float] | None] = (None, None),
    tool_frames: Sequence[str] = ("tool0", "tool0"),
    prefixes: Sequence[str] = ("a/", "b/"),
    dt: float = 1e-3,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
    solref: Sequence[float] | None = None,
    solimp: Sequence[float] = WELD_SOLIMP,
) -> TwoArmCell:
    """The cell: arm k from ``urdf_a``/``urdf_b`` with its base at ``base_poses[k]`` (4x4 in world),
    its URDF link ``tool_frames[k]`` welded to the box at ``grasps[k]`` (4x4, that frame's pose in
    the box frame). ``box_pose`` (4x4, default identity) is the box's initial pose: a consistent
    initial state puts each tool frame at box_pose @ grasps[k] (see solve_site_pose). ``solref``
    defaults to (2 dt, 1)."""
    if len(base_poses) != 2 or len(grasps) != 2 or len(locks) != 2 or len(tool_frames) != 2:
        raise ValueError("base_poses, grasps, locks, tool_frames: expected one entry per arm (two)")
    if len(prefixes) != 2 or len(set(prefixes)) != 2 or not all(prefixes):
        raise ValueError(f"prefixes: expected two different non-empty prefixes, got {list(prefixes)}")
    bases = [pose_matrix(p, f"base_poses[{k}]") for k, p in enumerate(base_poses)]
    holds = [pose_matrix(p, f"grasps[{k}]") for k, p in enumerate(grasps)]
    start = pose_matrix(np.eye(4) if box_pose is None else box_pose, "box_pose")
    ref = (2 * dt, 1.0) if solref is None else solref
    spec = build_cell_spec(
        [urdf_a, urdf_b], bases, box, holds, start, locks, tool_frames, prefixes, dt, gravity, ref, solimp
    )
    model = spec.compile()
    joints = moving_joint_names(model)
    arm_joints = tuple(tuple(j for j in joints if j.startswith(p)) for p in prefixes)
    return TwoArmCell(
        model=model,
        mjcf=spec.to_xml(),
        prefixes=(prefixes[0], prefixes[1]),
        arm_joints=(arm_joints[0], arm_joints[1]),
        tool_sites=(f"{prefixes[0]}tool", f"{prefixes[1]}tool"),
        grasp_sites=("grasp_0", "grasp_1"),
        welds=("weld_0", "weld_1"),
    )


def two_arm_cell_mjcf(*args: Any, **kwargs: Any) -> str:
    """The MJCF text of :func:`two_arm_cell` with the same arguments."""
    return two_arm_cell(*args, **kwargs).mjcf


def weld_rows(model: mujoco.MjModel, data: mujoco.MjData, weld: str) -> Array:
    """Indices of the weld's six constraint rows in data.efc_* (after mj_forward)."""
    mujoco = import_mujoco()
    eq = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, weld)
    if eq < 0:
        raise ValueError(f"weld: no equality constraint named {weld!r}")
    ne = data.nefc
    rows = np.flatnonzero(
        (data.efc_type[:ne] == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)) & (data.efc_id[:ne] == eq)
    )
    if rows.size != 6:
        raise ValueError(f"weld {weld!r}: expected 6 active constraint rows, found {rows.size}")
    return rows


def weld_wrench(model: mujoco.MjModel, data: mujoco.MjData, weld: str, box_joint: str = "box_free") -> Array:
    """(force, moment) that the arm applies to the box through ``weld``: the force and its moment
    about the weld's grasp site, both in world axes, as one 6-vector. Read after mj_forward (the
    efc_* arrays then belong to the current state)."""
    mujoco = import_mujoco()
    rows = weld_rows(model, data, weld)
    if mujoco.mj_isSparse(model):
        J = np.zeros((data.nefc, model.nv))
        mujoco.mju_sparse2dense(J, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr, data.efc_J_colind)
    else:
        J = data.efc_J[: data.nefc * model.nv].reshape(data.nefc, model.nv)
    generalized = J[rows].T @ data.efc_force[rows]
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, box_joint)
    dof, body = model.jnt_dofadr[j], model.jnt_bodyid[j]
    force = generalized[dof : dof + 3]  # free joint: linear dofs in world axes, at the body origin
    moment_origin = data.xmat[body].reshape(3, 3) @ generalized[dof + 3 : dof + 6]  # angular: body axes
    grasp = model.eq_obj2id[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, weld)]
    arm = data.site_xpos[grasp] - data.xpos[body]
    return np.concatenate([force, moment_origin - np.cross(arm, force)])


def weld_residual(model: mujoco.MjModel, data: mujoco.MjData, weld: str) -> tuple[float, float]:
    """(distance in m, angle in rad) between the weld's two site frames."""
    mujoco = import_mujoco()
    eq = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, weld)
    if eq < 0:
        raise ValueError(f"weld: no equality constraint named {weld!r}")
    a, b = model.eq_obj1id[eq], model.eq_obj2id[eq]
    rel = data.site_xmat[a].reshape(3, 3).T @ data.site_xmat[b].reshape(3, 3)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rel.reshape(-1))
    angle = 2 * float(np.arctan2(np.linalg.norm(quat[1:]), abs(quat[0])))  # accurate near 0, unlike acos
    return float(np.linalg.norm(data.site_xpos[a] - data.site_xpos[b])), angle
