"""The README's example for a 6-DoF arm runs as printed and does what it says."""

from __future__ import annotations

import contextlib
import io
import re

from conftest import ROOT


def test_the_readme_example_for_a_6_dof_arm_runs():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    example = next(b for b in blocks if 'load_model("ur5")' in b)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(example, "README.md", "exec"), {})  # noqa: S102 - the repository's own example
    value, unit = printed.getvalue().split()
    assert unit == "mm" and float(value) < 1e-3  # the tool ends on the reference's last point
