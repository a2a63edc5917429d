"""``load_model`` and :class:`Model`: one API over every generated system and backend.

Pinocchio-like: a model is loaded once; each algorithm is a method taking plain arrays, with the
parameter vector ``pi`` last (defaulting to the description's nominal values).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .backends.casadi import CasadiBackend

GENERATED = Path(os.environ.get("COOPGEN_GENERATED", Path(__file__).resolve().parent.parent / "generated"))

Array = NDArray[np.float64]


def available_models(root: Path | None = None) -> list[str]:
    """Names of the systems in ``generated/``."""
    root = root or GENERATED
    return sorted(p.parent.name for p in root.glob("*/model.json"))


def load_model(name_or_path: str | Path, backend: str = "casadi") -> Model:
    """Load a generated system by name (``"paper-arm"``) or by the path of its folder in
    ``generated/``. ``backend`` is ``"casadi"`` (saved Functions) or ``"c"`` (the generated C,
    compiled once into a cache)."""
    path = Path(name_or_path)
    folder = path if (path / "model.json").exists() else GENERATED / str(name_or_path)
    if not (folder / "model.json").exists():
        raise ValueError(
            f"model {str(name_or_path)!r}: no generated system there; "
            f"available: {', '.join(available_models()) or 'none (run `make generate`)'}"
        )
    meta = json.loads((folder / "model.json").read_text())
    if backend == "casadi":
        impl: Any = CasadiBackend(folder, sorted(meta["functions"]))
    elif backend == "c":
        from .backends.c import CBackend

        impl = CBackend(folder, meta)
    else:
        raise ValueError(f"backend {backend!r}: expected 'casadi' or 'c'")
    return Model(folder, meta, impl)


def as_vector(x: ArrayLike, n: int, name: str) -> Array:
    """``x`` as a float vector of length ``n``; a wrong shape or a non-finite entry is a
    ``ValueError`` naming the argument."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} numbers, got {x!r}") from None
    if arr.shape != (n,):
        if arr.size == n and arr.ndim == 2 and 1 in arr.shape:
            arr = arr.reshape(n)
        else:
            raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains a non-finite value: {arr.tolist()}")
    return arr


class Model:
    """A generated system: joint-space dynamics, regressor and tool kinematics."""

    def __init__(self, folder: Path, meta: dict[str, Any], backend: Any):
        self.folder = folder
        self.meta = meta
        self.backend = backend
        self.name: str = meta["name"]
        self.kind: str = meta["kind"]
        self.n: int = int(meta["n_joints"])
        self.param_names: list[str] = list(meta["param_names"])
        self.param_sets: dict[str, Array] = {
            k: np.asarray(v, dtype=float) for k, v in meta["param_sets"].items()
        }
        self.base_parameters: list[str] = list(meta["base_parameters"]["expressions"])
        self.gravity: float = float(meta["gravity"])
        self._closure_checked = "constraint_residual" in meta["functions"]

    def __repr__(self) -> str:
        return (
            f"Model({self.name!r}, n={self.n}, params={len(self.param_names)}, backend={self.backend.name!r})"
        )

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    # --- argument handling -------------------------------------------------------------------
    def _q(self, x: ArrayLike, name: str) -> Array:
        return as_vector(x, self.n, name)

    def _q_chain(self, q: ArrayLike) -> Array:
        """Joint angles at which the dynamics are evaluated: for a chain closed by numerical
        inverse kinematics, also checked to keep every contact."""
        qv = self._q(q, "q")
        if self._closure_checked:
            from .cooperative import check_closure

            check_closure(self, qv)
        return qv

    def _pi(self, pi: ArrayLike | None) -> Array:
        if pi is None:
            return self.param_sets["nominal"]
        return as_vector(pi, self.n_params, "pi")

    # --- dynamics ----------------------------------------------------------------------------
    def H(self, q: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Joint-space inertia matrix H(q), n x n."""
        return self.backend.call("H", self._q_chain(q), self._pi(pi))

    def C(self, q: ArrayLike, qd: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Coriolis/centrifugal matrix in Christoffel form: H' - 2C is skew."""
        return self.backend.call("C", self._q_chain(q), self._q(qd, "qd"), self._pi(pi))

    def G(self, q: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Gravity torques G(q), length n."""
        return self.backend.call("G", self._q_chain(q), self._pi(pi)).reshape(self.n)

    def Y(self, q: ArrayLike, qd: ArrayLike, v: ArrayLike, a: ArrayLike) -> Array:
        """Slotine-Li regressor: Y(q, q', v, a) pi = H a + C(q, q') v + G, n x n_params."""
        return self.backend.call("Y", self._q_chain(q), self._q(qd, "qd"), self._q(v, "v"), self._q(a, "a"))

    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, pi: ArrayLike | None = None
    ) -> Array:
        """tau = H qdd + C qd + G."""
        args = (self._q_chain(q), self._q(qd, "qd"), self._q(qdd, "qdd"), self._pi(pi))
        return self.backend.call("inverse_dynamics", *args).reshape(self.n)

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, pi: ArrayLike | None = None
    ) -> Array:
        """qdd = H^-1 (tau - C qd - G)."""
        args = (self._q_chain(q), self._q(qd, "qd"), self._q(tau, "tau"), self._pi(pi))
        return self.backend.call("forward_dynamics", *args).reshape(self.n)

    # --- kinematics --------------------------------------------------------------------------
    def tool_position(self, q: ArrayLike) -> Array:
        """Tool point in the base frame, metres."""
        return self.backend.call("tool_position", self._q(q, "q")).reshape(3)

    def tool_jacobian(self, q: ArrayLike) -> Array:
        """d(tool position)/dq, 3 x n."""
        return self.backend.call("tool_jacobian", self._q(q, "q"))

    def tool_jdot_qd(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """J'(q, q') q', the velocity-product part of the tool's acceleration."""
        return self.backend.call("tool_jdot_qd", self._q(q, "q"), self._q(qd, "qd")).reshape(3)

    def ik(self, p: ArrayLike, q0: ArrayLike | None = None) -> Array:
        """Joint angles that put the tool point at ``p`` (the description's preferred branch,
        elbow-up for the paper's arm). A point out of reach raises ``ValueError``."""
        from .kinematics import inverse_kinematics

        return inverse_kinematics(self, as_vector(p, 3, "p"), None if q0 is None else self._q(q0, "q0"))

    # --- cooperative systems -----------------------------------------------------------------
    @property
    def is_cooperative(self) -> bool:
        return self.kind == "cooperative"

    def arm_configurations(self, q: ArrayLike) -> list[Array]:
        """Every arm's joint vector at reduced coordinates ``q`` (arm 1's joints); for a single
        arm, ``[q]``. A ``q`` at which an arm cannot keep its contact raises ``ValueError``."""
        qv = self._q(q, "q")
        if not self.is_cooperative:
            return [qv.copy()]
        from .cooperative import arm_configurations

        return arm_configurations(self, qv)

    def distribute(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, squeeze: float = 0.0) -> list[Array]:
        """Per-arm joint torques P_i whose reduced torque sum_i W_i^T P_i is ``tau``: the
        minimum-norm split (equal sharing when the arms move alike), plus ``squeeze`` newtons of
        internal force along the contact line (positive compresses the object), which adds no
        reduced torque. For a single arm, ``[tau]``."""
        qv, tv = self._q(q, "q"), self._q(tau, "tau")
        self._q(qd, "qd")
        if not np.isfinite(squeeze):
            raise ValueError(f"squeeze: must be finite, got {squeeze!r}")
        if not self.is_cooperative:
            if squeeze != 0.0:
                raise ValueError(f"squeeze = {squeeze}: {self.name!r} is one arm, it has no contact line")
            return [tv.copy()]
        from .cooperative import distribute

        return distribute(self, qv, tv, float(squeeze))
