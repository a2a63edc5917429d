"""A description that points at a URDF another installed package ships (``kind = "urdf"``), with
the chain to take from it:

    kind = "urdf"
    name = "panda"
    package = "example-robot-data"                       # a distribution installed with pip
    file = "robots/panda_description/urdf/panda.urdf"    # the end of the file's path in it
    tip = "panda_hand_tcp"                               # optional: base, tip, lock as coopgen derive
    lock = { panda_finger_joint1 = 0.0, panda_finger_joint2 = 0.0 }

So a real robot's file is read where its package installed it, at derivation time, and is never
copied into the project. Where the package is not installed the description raises
:class:`PackageMissing`, which generation treats as "keep the system generated before".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path, PurePosixPath

from .fields import DescriptionError, FieldReader
from .files import read_toml

REFERENCE_KEYS = ("kind", "name", "title", "package", "file", "base", "tip", "lock")


class PackageMissing(DescriptionError):
    """The package that holds the URDF is not installed here."""


@dataclass(frozen=True)
class UrdfReference:
    path: Path  # the reference file
    name: str
    package: str
    file: str
    base: str | None
    tip: str | None
    locks: tuple[tuple[str, float], ...]

    def locate(self) -> Path:
        """The URDF's path in the installed package."""
        try:
            dist = metadata.distribution(self.package)
        except metadata.PackageNotFoundError:
            raise PackageMissing(
                f"{self.path}: field 'package' = {self.package!r}: not installed "
                f"(pip install {self.package}; the test extra has it)"
            ) from None
        want = PurePosixPath(self.file).parts
        hits = [f for f in dist.files or [] if PurePosixPath(str(f)).parts[-len(want) :] == want]
        if len(hits) != 1:
            found = "no file" if not hits else f"{len(hits)} files"
            raise DescriptionError(
                f"{self.path}: field 'file' = {self.file!r}: {found} of {self.package} ends so"
            )
        return Path(dist.locate_file(hits[0])).resolve()


def load_urdf_reference(path: Path) -> UrdfReference:
    data, _ = read_toml(path)
    FieldReader(path, {}, {}).keys(data, "", REFERENCE_KEYS)
    return parse_urdf_reference(data, path)


def parse_urdf_reference(data: dict, path: Path, where: str = "") -> UrdfReference:
    """The reference in ``data`` (the keys of REFERENCE_KEYS; ``where`` prefixes the fields named
    in errors, for a reference written inside another file's table)."""
    r = FieldReader(path, {}, {})
    at = f"{where}." if where else ""
    name = r.name(data, "name", f"{at}name", system=True)
    package = data.get("package")
    if not isinstance(package, str) or not package.replace("-", "").replace("_", "").isalnum():
        raise r.fail(f"{at}package", package, "expected the name of an installed distribution")
    file = data.get("file")
    parts = PurePosixPath(file).parts if isinstance(file, str) else ()
    if (
        not parts
        or file.startswith("/")
        or any(p in ("..", ".") for p in parts)
        or not file.endswith(".urdf")
    ):
        raise r.fail(f"{at}file", file, "expected a relative path ending in .urdf, without '..'")
    links = {k: data.get(k) for k in ("base", "tip")}
    for key, value in links.items():
        if value is not None and not isinstance(value, str):
            raise r.fail(f"{at}{key}", value, "expected a link name")
    lock = data.get("lock", {})
    if not isinstance(lock, dict) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in lock.values()
    ):
        raise r.fail(f"{at}lock", lock, "expected a table of joint = value (rad or m)")
    locks = tuple((str(k), float(v)) for k, v in lock.items())
    return UrdfReference(path, name, package, file, links["base"], links["tip"], locks)
