"""``python -m coopgen_derive.notebooks.build [--out DIR] [names...]``: execute the notebooks.

Each ``NN_*.py`` (jupytext percent format) is converted to a notebook, executed top to bottom by
a fresh kernel of this very interpreter (so the venv's packages, never a globally registered
kernel), and written to ``DIR`` as ``.ipynb`` and ``.html``. The HTML renders offline: its
formulas are MathML, made at build time (``offline.py``), and it loads nothing from the network.
Any cell that raises, or runs longer than the per-cell limit, or a formula that cannot be
rendered, fails the build. The tests call :func:`execute` the same way.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import jupytext
import nbformat
from jupyter_client.kernelspec import KernelSpec, KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CELL_TIMEOUT = 300  # seconds per cell


class _ThisInterpreter(KernelSpecManager):
    """Every kernel name resolves to an ipykernel running on ``sys.executable``."""

    def get_kernel_spec(self, kernel_name: str) -> KernelSpec:
        from ipykernel.kernelspec import RESOURCES, get_kernel_dict

        spec = get_kernel_dict()
        # Frozen standard-library modules make the kernel's debugger warn on every start; the
        # notebooks never debug, so the kernel runs without them (and says nothing).
        spec["argv"] = [spec["argv"][0], "-Xfrozen_modules=off", *spec["argv"][1:]]
        spec["env"] = {**spec.get("env", {}), "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
        return KernelSpec(resource_dir=RESOURCES, **spec)


def notebook_paths() -> list[Path]:
    """The notebooks, in reading order."""
    return sorted(HERE.glob("[0-9][0-9]_*.py"))


def execute(path: Path, timeout: int = CELL_TIMEOUT) -> nbformat.NotebookNode:
    """Read a percent-format notebook, run every cell with the repository root as working
    directory, and return the executed notebook; raise ``nbclient`` 's error on a failing cell."""
    nb = jupytext.read(path)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    # IPC sockets in a private folder: the kernel is local, and over TCP it warns that the channel
    # is unencrypted on every start.
    sockets = tempfile.mkdtemp(prefix="coopgen-kernel-")
    km = KernelManager(
        kernel_name="python3", kernel_spec_manager=_ThisInterpreter(), transport="ipc",
        ip=str(Path(sockets) / "kernel"),
    )  # fmt: skip
    client = NotebookClient(
        nb, km=km, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    )
    try:
        client.execute()
    finally:
        # The client shuts down only kernels it started itself; this one is ours to end (else it
        # lingers until this process exits, then warns that its parent has gone).
        if km.has_kernel:
            km.shutdown_kernel(now=True)
        shutil.rmtree(sockets, ignore_errors=True)
    return nb


class FormulaError(ValueError):
    """A formula of a notebook that cannot be rendered to MathML."""


def write(nb: nbformat.NotebookNode, out: Path, stem: str) -> None:
    from .offline import offline_html

    out.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, out / f"{stem}.ipynb")
    html, failed = offline_html(nb)
    if failed:
        raise FormulaError(f"{stem}: {len(failed)} formula(s) cannot be rendered, the first: {failed[0]!r}")
    (out / f"{stem}.html").write_text(html)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m coopgen_derive.notebooks.build", description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "docs")
    parser.add_argument("names", nargs="*", help="notebook stems or file names (default: all)")
    args = parser.parse_args(argv)
    paths = notebook_paths()
    if args.names:
        wanted = {Path(n).stem for n in args.names}
        unknown = wanted - {p.stem for p in paths}
        if unknown:
            print(f"error: no such notebook: {', '.join(sorted(unknown))}", file=sys.stderr)
            return 2
        paths = [p for p in paths if p.stem in wanted]
    total = time.perf_counter()
    failed = []
    for path in paths:
        t0 = time.perf_counter()
        try:
            nb = execute(path)
            write(nb, args.out, path.stem)
        except (CellExecutionError, FormulaError) as exc:
            # Keep going: one broken notebook should not hide the state of the others.
            print(f"  {path.stem:<24} FAILED\n{exc}", file=sys.stderr)
            failed.append(path.stem)
            continue
        print(f"  {path.stem:<24} {time.perf_counter() - t0:6.1f} s")
    print(f"wrote {len(paths) - len(failed)} notebooks to {args.out} in {time.perf_counter() - total:.1f} s")
    if failed:
        print(f"error: {len(failed)} notebook(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
