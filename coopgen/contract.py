"""The contract between the derivation and the runtime: every generated function, once.

Each :class:`FunctionSpec` names a function, its inputs and outputs (each an :class:`Arg` with a
shape in terms of ``n``, the joints of the system's coordinates, ``p``, its parameters, and ``m``,
the joints of all arms of a cooperative system; a cell (``kind = "cell"``, coordinates the object's
pose) adds ``nx``, the entries of its configuration, and ``nw``, those of its grasp wrenches), which
systems have it and whether the standalone C has it. The CasADi emitter, the C emitter and its
templates, both runtime backends, ``Model`` and the documentation read these tables; no other
signature table exists. A controller's C step is declared by the controller class itself
(``coopgen.control``), from the same :data:`ARGS`.

Shapes are those the runtime returns: a vector has shape ``(k,)``, a matrix ``(rows, cols)``; the C
arrays hold the same entries, matrices row-major. A whole-run simulator (one per controller, declared
by the controller class from :data:`RUN_ARGS`) also has arrays whose length is counted from its int
arguments (:data:`RUN_DIMS`), scalars passed by value, and a function pointer.
"""

from __future__ import annotations

from dataclasses import dataclass

Dim = int | str  # a number, or "n", "p", "m", "nx", "nw", or one of RUN_DIMS

# Lengths of a whole run's arrays, counted from the simulator's int arguments: the reference and the
# disturbance are sampled on the RK4 grid t_j = j dt / 2 (j = 0 .. 2 steps), the log at every
# decimation-th step (k = 0, d, 2d, ... <= steps). Values: the C expression.
RUN_DIMS = {"grid": "(2 * steps + 1)", "rows": "(steps / decimation + 1)"}


def c_dim(d: Dim) -> str:
    """One dimension as C writes it: a number, the header's macro (N, P, M, NX, NW) or a run's count."""
    return str(d) if isinstance(d, int) else RUN_DIMS.get(d, d.upper())


def run_sizes(steps: int, decimation: int) -> dict[str, int]:
    """The values of :data:`RUN_DIMS` for a run of ``steps`` steps logged every ``decimation``."""
    return {"grid": 2 * steps + 1, "rows": steps // decimation + 1}


@dataclass(frozen=True)
class Arg:
    """One input or output array (or an int flag, ``shape = ()`` and ``flag``)."""

    name: str
    shape: tuple[Dim, ...]
    unit: str
    doc: str
    flag: bool = False  # an int in C, a bool in Python
    nullable: bool = False  # may be NULL in C (None in Python): "not given"
    integer: bool = False  # an int in C and in Python (a count); an output is an int *
    function: str | None = None  # a pointer to a function with the signature of FUNCTIONS[function]

    @property
    def scalar(self) -> bool:
        """A double passed by value (shape ``()``, neither a flag, an int nor a function)."""
        return self.shape == () and not (self.flag or self.integer or self.function)

    @property
    def array(self) -> bool:
        """An array of doubles (``const double *`` or ``double *`` in C)."""
        return self.shape != ()

    def size(self, sizes: dict[str, int]) -> tuple[int, ...]:
        """The concrete shape for a system's ``{"n": ..., "p": ..., "m": ...}`` (and, for a run,
        the values of :data:`RUN_DIMS`)."""
        return tuple(d if isinstance(d, int) else sizes[d] for d in self.shape)

    def c_length(self) -> str:
        """The number of doubles in C, in the header's macros N, P and M and the run's counts."""
        parts = [c_dim(d) for d in self.shape]
        return " * ".join(parts) if parts else "1"


def _args(*items: Arg) -> dict[str, Arg]:
    return {a.name: a for a in items}


ARGS: dict[str, Arg] = _args(
    Arg("q", ("n",), "rad or m", "joint positions (rad for revolute, m for prismatic joints)"),
    Arg("qd", ("n",), "rad/s or m/s", "joint rates q'"),
    Arg("v", ("n",), "rad/s or m/s", "the velocity slot of Y(q, q', v, a) pi = H a + C(q, q') v + G"),
    Arg("a", ("n",), "rad/s^2 or m/s^2", "the acceleration slot of Y"),
    Arg("qdd", ("n",), "rad/s^2 or m/s^2", "joint accelerations q''"),
    Arg("tau", ("n",), "N m or N", "joint torques (forces for prismatic joints)"),
    Arg("pi", ("p",), "SI (kg, kg m, kg m^2)", "model parameters, in PARAM_NAMES order"),
    Arg("H", ("n", "n"), "kg m^2", "joint-space inertia matrix"),
    Arg("C", ("n", "n"), "kg m^2/s", "Coriolis/centrifugal matrix (Christoffel form)"),
    Arg("G", ("n",), "N m", "gravity torques"),
    Arg("Y", ("n", "p"), "N m per unit of pi_k", "regressor: Y[i*P + k] in C"),
    Arg("p", (3,), "m", "origin of the tool frame (the tool point) in the base frame"),
    Arg("R", (3, 3), "1", "rotation base <- tool frame"),
    Arg("J", (6, "n"), "m/rad; 1", "tool frame Jacobian [v; w], base frame: linear velocity of p on top"),
    Arg("jdot_qd", (6,), "m/s^2; rad/s^2", "J'(q, q') q' of the tool frame Jacobian"),
    Arg("Jp", (3, "n"), "m/rad", "tool point Jacobian dp/dq (the top rows of J)"),
    Arg("jpdot_qd", (3,), "m/s^2", "Jp'(q, q') q'"),
    Arg("q_arms", ("m",), "rad", "every arm's joints, arm after arm"),
    Arg("W", ("m", "n"), "1", "constraint map: q_arms' = W q'"),
    Arg("residual", (3,), "m", "the following arm's tool point minus its contact point"),
    Arg("tau_arms", ("m",), "N m per N", "every arm's joint torques of a unit squeeze force"),
    Arg("q_des", ("n",), "rad", "desired joint positions"),
    Arg("qd_des", ("n",), "rad/s", "desired joint rates"),
    Arg("qdd_des", ("n",), "rad/s^2", "desired joint accelerations"),
    Arg("lambda", ("n",), "1/s", "diagonal of Lambda"),
    Arg("kd", ("n",), "N m s/rad", "diagonal of K_D"),
    # a cell: coordinates the object's pose and the posture joints, velocity the object's twist
    Arg(
        "x", ("nx",), "m; 1; rad", "object position, quaternion (x, y, z, w) world <- object, posture joints"
    ),
    Arg(
        "xi", ("n",), "m/s; rad/s", "object twist [v; w] (world axes, v of its frame's origin), posture rates"
    ),
    Arg("xidot", ("n",), "m/s^2; rad/s^2", "xi': the object's [v'; w'], the posture joints' accelerations"),
    Arg(
        "F",
        ("n",),
        "N; N m",
        "generalized force: wrench on the object (moment about its origin), posture torques",
    ),
    Arg("Lambda", ("n", "n"), "kg; kg m; kg m^2", "object-space inertia Lambda(x)"),
    Arg("mu", ("n", "n"), "kg/s; kg m/s; kg m^2/s", "object-space Coriolis matrix: Lambda' - 2 mu is skew"),
    Arg("g", ("n",), "N; N m", "object-space gravity force"),
    Arg(
        "closure",
        ("nw",),
        "m; rad",
        "each grasp's error: its frame minus the arm's tool frame (position, angle)",
    ),
    Arg("qd_arms", ("m",), "rad/s", "every arm's joint rates, arm after arm"),
    Arg("qdd_arms", ("m",), "rad/s^2", "every arm's joint accelerations"),
    Arg("arm_torques", ("m",), "N m", "every arm's joint torques, arm after arm"),
    Arg(
        "wrenches",
        ("nw",),
        "N; N m",
        "each grasp's wrench on the object (moment about the grasp point), world",
    ),
    Arg(
        "internal",
        (6,),
        "N; N m",
        "internal wrench: arm 1's on the object about its origin against arm 2's, object axes",
    ),
    Arg("x_rate", ("nx",), "m/s; 1/s; rad/s", "x' of the configuration"),
)


@dataclass(frozen=True)
class FunctionSpec:
    """One generated function. ``c_name`` is its C name after the system prefix; ``kinds`` the
    system kinds that have it ("closure": cooperative systems whose following arms are solved
    numerically); ``in_c`` whether the standalone C has it (the others come from CasADi)."""

    name: str
    c_name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    summary: str
    kinds: tuple[str, ...] = ("arm", "cooperative")
    in_c: bool = True

    def args(self, table: dict[str, Arg] = ARGS) -> list[Arg]:
        return [table[a] for a in self.inputs + self.outputs]


def _cell(name: str, inputs: tuple[str, ...], outputs: tuple[str, ...], summary: str) -> FunctionSpec:
    return FunctionSpec(name, name, inputs, outputs, summary, kinds=("cell",))


# A cell's functions: the object-space model (Lambda, mu, g, Y_o in the coordinates x of the
# object's pose and postures) and the per-arm maps; each computes the arms' joints from x itself.
CELL_FUNCTIONS = (
    _cell("cell_arm_configurations", ("x",), ("q_arms",), "Every arm's joints at x (inverse kinematics)."),
    _cell("cell_closure", ("x",), ("closure",), "How far each arm's tool frame is from its grasp at x."),
    _cell("cell_inertia", ("x", "pi"), ("Lambda",), "Lambda(x) = M_o + sum W_i^T H_i W_i."),
    _cell("cell_coriolis", ("x", "xi", "pi"), ("mu",), "mu(x, xi): Lambda' - 2 mu is skew."),
    _cell("cell_gravity", ("x", "pi"), ("g",), "g(x), the object-space gravity force."),
    _cell("cell_regressor", ("x", "xi", "v", "a"), ("Y",), "Y_o(x, xi, v, a) pi = Lambda a + mu v + g."),
    _cell("cell_inverse_dynamics", ("x", "xi", "xidot", "pi"), ("F",), "F = Lambda xi' + mu xi + g."),
    _cell("cell_forward_dynamics", ("x", "xi", "F", "pi"), ("xidot",), "xi' = Lambda^-1 (F - mu xi - g)."),
    _cell("cell_arm_maps", ("x",), ("W",), "W(x) with q_arms' = W xi (F = W^T arm_torques)."),
    _cell(
        "cell_arm_motion",
        ("x", "xi", "xidot"),
        ("qd_arms", "qdd_arms"),
        "Every arm's joint rates and accelerations.",
    ),
    _cell(
        "cell_distribute",
        ("x", "xi", "F", "internal", "pi"),
        ("arm_torques", "wrenches"),
        "Joint torques for F: minimum-norm grasp wrenches plus the internal wrench.",
    ),
    _cell("cell_internal_wrench", ("x", "wrenches"), ("internal",), "The internal wrench of grasp wrenches."),
    _cell("cell_pose_rate", ("x", "xi"), ("x_rate",), "x' from xi (quaternion' = 1/2 w (x) quaternion)."),
)


FUNCTIONS: dict[str, FunctionSpec] = {
    f.name: f
    for f in (
        FunctionSpec("H", "mass_matrix", ("q", "pi"), ("H",), "H(q) for parameters pi."),
        FunctionSpec(
            "C",
            "coriolis_matrix",
            ("q", "qd", "pi"),
            ("C",),
            "C(q, q') in Christoffel form: H' - 2C is skew, C q' the velocity torques.",
        ),
        FunctionSpec("G", "gravity", ("q", "pi"), ("G",), "G(q), the gravity torques."),
        FunctionSpec(
            "Y",
            "regressor",
            ("q", "qd", "v", "a"),
            ("Y",),
            "Slotine-Li regressor: Y(q, q', v, a) pi = H(q) a + C(q, q') v + G(q).",
        ),
        FunctionSpec(
            "inverse_dynamics",
            "inverse_dynamics",
            ("q", "qd", "qdd", "pi"),
            ("tau",),
            "tau = H(q) q'' + C(q, q') q' + G(q).",
        ),
        FunctionSpec(
            "forward_dynamics",
            "forward_dynamics",
            ("q", "qd", "tau", "pi"),
            ("qdd",),
            "q'' = H(q)^-1 (tau - C(q, q') q' - G(q)).",
        ),
        FunctionSpec("tool_position", "tool_position", ("q",), ("p",), "Tool point position."),
        FunctionSpec("tool_pose", "tool_pose", ("q",), ("p", "R"), "Tool frame: position and rotation."),
        FunctionSpec(
            "tool_jacobian", "tool_jacobian", ("q",), ("J",), "Tool frame Jacobian, 6 x N: [v; w] = J q'."
        ),
        FunctionSpec(
            "tool_jdot_qd",
            "tool_jdot_qd",
            ("q", "qd"),
            ("jdot_qd",),
            "The velocity-product part of the tool frame's acceleration: [a; alpha] = J q'' + J' q'.",
        ),
        FunctionSpec(
            "tool_point_jacobian", "tool_point_jacobian", ("q",), ("Jp",), "Tool point Jacobian, 3 x N."
        ),
        FunctionSpec(
            "tool_point_jdot_qd",
            "tool_point_jdot_qd",
            ("q", "qd"),
            ("jpdot_qd",),
            "The velocity-product part of the tool point's acceleration.",
        ),
        FunctionSpec(
            "arm_configurations",
            "arm_configurations",
            ("q",),
            ("q_arms",),
            "Every arm's joints at the reduced coordinates q.",
            kinds=("cooperative",),
            in_c=False,
        ),
        FunctionSpec(
            "constraint_map",
            "constraint_map",
            ("q",),
            ("W",),
            "W(q) with q_arms' = W q'.",
            kinds=("cooperative",),
        ),
        FunctionSpec(
            "constraint_residual",
            "constraint_residual",
            ("q",),
            ("residual",),
            "How far the following arm's tool point is from its contact point.",
            kinds=("closure",),
            in_c=False,
        ),
        FunctionSpec(
            "squeeze_torques",
            "squeeze_torques",
            ("q",),
            ("tau_arms",),
            "Every arm's joint torques of a unit internal force along the contact line.",
            kinds=("cooperative",),
            in_c=False,
        ),
        *CELL_FUNCTIONS,
        FunctionSpec(
            "printed_Y",
            "printed_regressor",
            ("q", "qd", "v", "a"),
            ("Y",),
            "The paper's appendix regressor Y0(q, q', v0, a0) exactly as printed (for its errata).",
            kinds=("paper",),
        ),
    )
}

# The joint-space dynamics every system has (and the C of every system carries).
DYNAMICS = ("H", "C", "G", "Y", "inverse_dynamics", "forward_dynamics")
KINEMATICS = (
    "tool_position",
    "tool_pose",
    "tool_jacobian",
    "tool_jdot_qd",
    "tool_point_jacobian",
    "tool_point_jdot_qd",
)


# The arguments every controller's whole-run simulator has besides the controller's own gains
# (coopgen.control.base.simulation_spec puts them together).
RUN_ARGS: dict[str, Arg] = _args(
    Arg("q0", ("n",), "rad or m", "joint positions at t = 0"),
    Arg("qd0", ("n",), "rad/s or m/s", "joint rates at t = 0"),
    Arg(
        "regressor", (), "", "the controller's Y(q, q', v, a): a function with the signature of "
        "<prefix>_regressor (e.g. <prefix>_printed_regressor); NULL: the system's own",
        nullable=True, function="Y",
    ),
    Arg("ref", ("grid", 3, "n"), "rad, rad/s, rad/s^2",
        "the reference at t_j = j dt / 2, j = 0 .. 2 steps: row j is (q_des, qd_des, qdd_des)"),
    Arg("dist", ("grid", "n"), "N m", "torque disturbance at the joints at the same times, or NULL",
        nullable=True),
    Arg("plant_pi", ("p",), "SI (kg, kg m, kg m^2)", "the plant's (true) parameters"),
    Arg("friction", (), "1", "joint friction: the fraction of |tau_i| lost against the motion, 0..1"),
    Arg("friction_speed", (), "rad/s", "v_s of the friction's tanh(q'_i / v_s), > 0"),
    Arg("effort", ("n",), "N m or N", "the joints' effort limits, >= 0: the joints apply the "
        "controller's torque clipped to +-effort (before the friction), or NULL: no clip", nullable=True),
    Arg("dt", (), "s", "the RK4 step, > 0"),
    Arg("steps", (), "", "number of RK4 steps, >= 1", integer=True),
    Arg("hold", (), "", "the control is sampled every hold steps and held (zero-order), >= 1; 0: the "
        "control at every RK4 stage", integer=True),
    Arg("decimation", (), "", "the log keeps every decimation-th step, >= 1", integer=True),
    Arg("error_bound", (), "rad", "the run stops when some |e_i| exceeds this, > 0 (INFINITY: never)"),
    Arg("log_q", ("rows", "n"), "rad or m", "joint positions at the logged steps"),
    Arg("log_qd", ("rows", "n"), "rad/s or m/s", "joint rates at the logged steps"),
    Arg("log_tau", ("rows", "n"), "N m or N", "the controller's torque applied from each logged step"),
    Arg("log_V", ("rows",), "J", "the controller's Lyapunov function at the logged steps"),
    Arg("q_stop", ("n",), "rad or m", "joint positions of the first state that broke the error bound"),
    Arg("stopped_at", (), "", "steps when the run completed, else the step of the first state it "
        "could not continue from (the log holds the steps before it)", integer=True),
)  # fmt: skip
RUN_INPUTS = ("regressor", "ref", "dist", "plant_pi", "friction", "friction_speed", "effort", "dt", "steps",
              "hold", "decimation", "error_bound")  # fmt: skip
RUN_OUTPUTS = ("log_q", "log_qd", "log_tau", "log_V")
RUN_RESULTS = ("q_stop", "stopped_at")
