"""Cells for the tests: the shipped cell descriptions derived once into build/cells (generation's
own incremental index decides whether anything changed), and a Pinocchio model of the whole closed
chain built from the same files by this module alone: both arms from their URDFs (Pinocchio's own
parser, the locks by buildReducedModel), the object a free body, each grasp a 6-D (or 3-D)
rigid constraint between the arm's tool frame and the object's grasp frame. Consistent states are
made here by Pinocchio's kinematics (Newton on log3 errors, along a path from the nominal pose),
never by the derivation's inverse kinematics.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from conftest import ROOT
from robots import example_robot

CELLS = ROOT / "derivation" / "models" / "cells"
BUILD = ROOT / "build" / "cells"
_DERIVED: dict[str, Path] = {}


def cell_folder(name: str) -> Path:
    """The derived system of derivation/models/cells/<name>.toml (derived on first use)."""
    if name not in _DERIVED:
        from coopgen_derive.generate import generate

        generate(BUILD, [CELLS / f"{name}.toml"], log=lambda line: None)
        _DERIVED[name] = BUILD / name
    return _DERIVED[name]


ANGLE = re.compile(r"(-?)\s*(\d+(?:\.\d*)?)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?")


def angle(v) -> float:
    """A number, or a multiple of pi as the cell files write them ("pi", "-pi/2", "2*pi/3")."""
    if not isinstance(v, str):
        return float(v)
    m = ANGLE.fullmatch(v.strip())
    assert m, f"not a multiple of pi: {v!r}"
    sign, times, over = m.groups()
    return (-1.0 if sign else 1.0) * float(times or 1) * np.pi / float(over or 1)


def rpy_matrix(rpy) -> np.ndarray:
    import pinocchio as pin

    return pin.rpy.rpyToMatrix(*[angle(v) for v in rpy])


@dataclass
class PinArm:
    name: str
    joints: list[int]  # joint ids in the whole model
    tool: int  # frame id of the tool frame
    grasp: object  # pin.SE3: the tool frame in the object frame
    kind: str
    posture: list[int]  # indices into the arm's joints
    seed: np.ndarray
    idx: slice = field(default_factory=lambda: slice(0))


class PinCell:
    """Both arms and the object of a cell file in one Pinocchio model."""

    def __init__(self, name: str):
        import pinocchio as pin

        spec = tomllib.loads((CELLS / f"{name}.toml").read_text())
        self.spec = spec
        model = pin.Model()
        self.arms: list[PinArm] = []
        grasps = {g["arm"]: g for g in spec["grasps"]}
        for arm in spec["arms"]:
            sub = pin.buildModelFromUrdf(str(example_robot(arm["file"].removeprefix("robots/"))))
            if arm.get("lock"):
                ids = [sub.getJointId(j) for j in arm["lock"]]
                q0 = pin.neutral(sub)
                for j, value in arm["lock"].items():
                    q0[sub.joints[sub.getJointId(j)].idx_q] = value
                sub = pin.buildReducedModel(sub, ids, q0)
            prefix = f"{arm['name']}/"
            for i in range(1, sub.njoints):
                sub.names[i] = prefix + sub.names[i]
            for i in range(1, len(sub.frames)):
                f = sub.frames[i]
                f.name = prefix + f.name
                sub.frames[i] = f
            base = pin.SE3(
                rpy_matrix(arm["base"].get("rpy", [0, 0, 0])), np.array(arm["base"]["origin"], float)
            )
            start = model.njoints
            model = pin.appendModel(model, sub, 0, base)
            names = [sub.names[i].removeprefix(prefix) for i in range(1, sub.njoints)]
            g = grasps[arm["name"]]
            grasp = pin.SE3(rpy_matrix(g.get("rpy", [0, 0, 0])), np.array(g["at"], float))
            posture = [names.index(j) for j in arm.get("posture", [])]
            joints = list(range(start, model.njoints))
            seed = np.array(arm["seed"], float)
            self.arms.append(PinArm(arm["name"], joints, 0, grasp, g["type"], posture, seed))
        for arm in self.arms:
            arm.tool = model.getFrameId(f"{arm.name}/{self.tip(arm.name)}")
            arm.idx = slice(model.joints[arm.joints[0]].idx_v, model.joints[arm.joints[-1]].idx_v + 1)
        obj = spec["object"]
        inertia = obj["inertia"]
        Ic = np.array(
            [
                [inertia["xx"], inertia.get("xy", 0), inertia.get("xz", 0)],
                [inertia.get("xy", 0), inertia["yy"], inertia.get("yz", 0)],
                [inertia.get("xz", 0), inertia.get("yz", 0), inertia["zz"]],
            ]
        )
        self.object_joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
        model.appendBodyToJoint(
            self.object_joint, pin.Inertia(obj["mass"], np.array(obj["com"], float), Ic), pin.SE3.Identity()
        )
        model.gravity.linear = np.array([0.0, 0.0, -9.81])
        self.model, self.data = model, model.createData()
        self.n_arms = model.nv - 6
        self.p_nom = np.array(obj["nominal"]["origin"], float)
        self.R_nom = rpy_matrix(obj["nominal"].get("rpy", [0, 0, 0]))
        self.constraints()
        self.q_nom = self.nominal_joints()

    def tip(self, arm_name: str) -> str:
        return next(a["tip"] for a in self.spec["arms"] if a["name"] == arm_name)

    def constraints(self) -> None:
        import pinocchio as pin

        self.cms = pin.StdVec_RigidConstraintModel()
        for arm in self.arms:
            f = self.model.frames[arm.tool]
            kind = pin.ContactType.CONTACT_6D if arm.kind == "rigid" else pin.ContactType.CONTACT_3D
            self.cms.append(
                pin.RigidConstraintModel(
                    kind, self.model, f.parentJoint, f.placement, self.object_joint, arm.grasp, pin.LOCAL
                )
            )
        self.cds = pin.StdVec_RigidConstraintData()
        for c in self.cms:
            self.cds.append(c.createData())
        pin.initConstraintDynamics(self.model, self.data, self.cms, self.cds)

    # --- kinematics -----------------------------------------------------------------------------
    def tool(self, q_arms: np.ndarray, arm: PinArm):
        """(pose, 6 x nv Jacobian in LOCAL_WORLD_ALIGNED) of the arm's tool frame."""
        import pinocchio as pin

        q = np.concatenate([q_arms, np.zeros(3), [0, 0, 0, 1.0]])
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getFrameJacobian(self.model, self.data, arm.tool, pin.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[arm.tool].copy(), J[:, : self.n_arms]

    def reach(self, q_arms: np.ndarray, arm: PinArm, target, damped: bool = False) -> np.ndarray:
        """q_arms with arm's free joints moved until its tool frame is at ``target`` (pin.SE3)."""
        import pinocchio as pin

        q = q_arms.copy()
        free = [j for j in range(arm.idx.stop - arm.idx.start) if j not in arm.posture]
        rows = 6 if arm.kind == "rigid" else 3
        for _ in range(100):
            M, J = self.tool(q, arm)
            e = np.concatenate(
                [target.translation - M.translation, pin.log3(target.rotation @ M.rotation.T)]
            )[:rows]
            if np.max(np.abs(e)) < 1e-14:
                return q
            Jf = J[:rows, arm.idx][:, free]
            step = (
                Jf.T @ np.linalg.solve(Jf @ Jf.T + 1e-4 * np.eye(rows), e)
                if damped
                else np.linalg.solve(Jf, e)
            )
            q[arm.idx.start + np.array(free)] += step
        raise ValueError(f"arm {arm.name}: cannot reach {target}")

    def nominal_joints(self) -> np.ndarray:
        import pinocchio as pin

        q = np.concatenate([a.seed for a in self.arms])
        for arm in self.arms:
            q = self.reach(q, arm, pin.SE3(self.R_nom, self.p_nom) * arm.grasp, damped=True)
        return q

    def joints_at(self, p: np.ndarray, R: np.ndarray, posture: np.ndarray) -> np.ndarray:
        """Both arms' joints holding the object at (p, R) with the posture joints at ``posture``,
        followed from the nominal pose in small steps (the branch the nominal pose is on)."""
        import pinocchio as pin

        start, end = pin.SE3(self.R_nom, self.p_nom), pin.SE3(R, p)
        q = self.q_nom.copy()
        post0 = np.array([q[a.idx][j] for a in self.arms for j in a.posture])
        for t in np.linspace(0, 1, 11)[1:]:
            pose = start * pin.exp6(t * pin.log6(start.inverse() * end))
            k = 0
            for arm in self.arms:
                for j in arm.posture:
                    q[arm.idx.start + j] = post0[k] + t * (posture[k] - post0[k])
                    k += 1
                q = self.reach(q, arm, pose * arm.grasp)
        return q

    def joint_rates(self, q: np.ndarray, p: np.ndarray, R: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """The arms' joint rates for the object twist xi[:6] (world axes, at its origin) and the
        posture rates xi[6:]."""
        qd = np.zeros(self.n_arms)
        k = 6
        for arm in self.arms:
            M, J = self.tool(q, arm)
            rows = 6 if arm.kind == "rigid" else 3
            r = M.translation - p
            target = np.concatenate([xi[:3] + np.cross(xi[3:6], r), xi[3:6]])[:rows]
            n = arm.idx.stop - arm.idx.start
            E = np.eye(n)[arm.posture]
            K = np.vstack([J[:rows, arm.idx], E])
            qd[arm.idx] = np.linalg.solve(K, np.concatenate([target, xi[k : k + len(arm.posture)]]))
            k += len(arm.posture)
        return qd

    def accelerations(self, q_arms, qd_arms, p, R, xi, tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(the arms' joint accelerations, the object's [p''; w'] in world axes, the grasp wrenches
        on the object (force, moment about the grasp point, world axes)) by pin.constraintDynamics."""
        import pinocchio as pin

        quat = pin.Quaternion(R).coeffs()
        vb, wb = R.T @ xi[:3], R.T @ xi[3:6]
        q = np.concatenate([q_arms, p, quat])
        v = np.concatenate([qd_arms, vb, wb])
        settings = pin.ProximalSettings(1e-14, 0.0, 1)
        a = pin.constraintDynamics(
            self.model, self.data, q, v, np.concatenate([tau, np.zeros(6)]), self.cms, self.cds, settings
        )
        pdd = R @ (a[self.n_arms : self.n_arms + 3] + np.cross(wb, vb))
        wd = R @ a[self.n_arms + 3 :]
        wrenches, k = [], 0
        for arm, cd in zip(self.arms, self.cds):
            rows = 6 if arm.kind == "rigid" else 3
            lam = self.data.lambda_c[k : k + rows]
            k += rows
            # the force the constraint applies to the arm, in the tool frame: the object gets minus it
            Rc = cd.oMc1.rotation
            wrenches.append(-np.concatenate([Rc @ lam[:3], Rc @ lam[3:6]])[:rows])
        return a[: self.n_arms], np.concatenate([pdd, wd]), np.concatenate(wrenches)
