"""The flags of ``coopgen simulate`` as overrides of a scenario's fields."""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import InputError
from ..scenario import Scenario

# the fields of a path that --waypoints replaces
WAYPOINTS_DROP = ("p1", "p2", "up", "relative", "orientation", "rotation", "q_start", "posture", "times",
                  "segment")  # fmt: skip


def flag_values(args: argparse.Namespace, sc: Scenario) -> dict[str, Any]:
    """{dotted field: value} for every flag given (None removes a field)."""
    out: dict[str, Any] = {}
    controller = args.controller or sc.controller
    if args.controller:
        out["controller"] = args.controller
    kind = sc.table("path")["kind"]
    if args.path is not None and kind != args.path:
        if kind not in ("line", "semicircle"):
            raise InputError(
                f"--path {args.path}: the scenario's path is a {kind} path (the system "
                f"{sc.data['system']!r} has {_joints(sc)} joints, no 3-D tool path); give --waypoints "
                "or a scenario file instead"
            )
        out["path.kind"] = args.path  # (a paper system's default is built for --path already)
    if args.waypoints is not None:  # points in the arm's base frame: nothing of the old path stays
        out.update({f"path.{key}": None for key in WAYPOINTS_DROP if key in sc.table("path")})
        out.update({"path.kind": "waypoints", "path.points": args.waypoints.tolist()})
    simple = {
        "duration": args.duration,
        "dt": args.dt,
        "path.T": args.T,
        "control_rate": args.control_rate,
        "disturbances.friction_percent": args.friction,
        "disturbances.payload_mass": args.payload,
        "error_bound": args.error_bound,
        f"{controller}.lam": args.lam,
        f"{controller}.kd": args.kd,
    }
    out.update({k: v for k, v in simple.items() if v is not None})
    if args.plant is not None:
        out["plant.parameters"] = _set_or_numbers(args.plant)
        out["plant.scale"] = None  # the flag gives the true parameters themselves
    if args.torque_disturbance:
        amp, *rest = args.torque_disturbance
        out["disturbances.torque_amplitude"] = amp
        out["disturbances.torque_frequency"] = rest[0] if rest else 1.0
    if args.no_projection:
        out.update({"adaptive.pi_lo": None, "adaptive.pi_hi": None})
    if args.norm_bound:
        out["robust.norm_bound"] = True
    if args.saturate:
        out["saturate"] = True
    return out


def _set_or_numbers(text: str) -> str | list[float]:
    try:
        return [float(x) for x in text.replace(";", ",").split(",") if x.strip()]
    except ValueError:
        return text  # a parameter-set name; the model decides whether it has it


def _joints(sc: Scenario) -> str:
    points = sc.table("path").get("points")
    return str(len(points[0])) if points else "not 3"


# the flags a cell scenario does not take (its path is the object's pose path, its plant has no
# friction, payload or torque disturbance): the others mean there what they mean for an arm
ARM_ONLY = ("path", "waypoints", "T", "control_rate", "friction", "payload", "torque_disturbance",
            "saturate", "error_bound")  # fmt: skip


def cell_flag_values(args: argparse.Namespace, sc: Scenario) -> dict[str, Any]:
    """:func:`flag_values` of a cell scenario, whose fields the joint-space-only flags do not name:
    any of those given is refused."""
    for name in ARM_ONLY:
        if getattr(args, name) not in (None, False, []):
            flag = "--" + name.replace("_", "-")
            raise InputError(
                f"{flag}: not a field of a cell scenario ({sc.data['system']!r} runs in object space); "
                "its fields are set with --set, e.g. --set path.lift=0.1"
            )
    return flag_values(args, sc)
