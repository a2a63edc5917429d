"""Notebook pages that render offline: every formula becomes MathML when the page is built
(latex2mathml), so the HTML needs no MathJax and nothing from the network; browsers draw MathML
themselves. The page template (``templates/offline``) is JupyterLab's without its script loads.

Formulas are the TeX of markdown cells and markdown outputs (``$...$``, ``$$...$$``, outside code)
and the ``text/latex`` outputs of IPython's ``Math``. One that latex2mathml cannot read (a parse
error, or a command it does not know and would print as text) is kept as code and counted, so
that the build can refuse it.
"""

from __future__ import annotations

import copy
import html
import re
from pathlib import Path

import nbformat
from latex2mathml.converter import convert

TEMPLATES = Path(__file__).resolve().parent / "templates"
CODE = re.compile(r"(```.*?```|`[^`\n]*`)", re.S)  # fenced blocks and inline code: no math inside
DISPLAY = re.compile(r"\$\$(.+?)\$\$", re.S)
INLINE = re.compile(r"(?<![\\$])\$(?!\$)([^$\n]+?)(?<!\\)\$")
UNKNOWN = re.compile(r">\\[A-Za-z]+<")  # a command latex2mathml does not know, left as text


class Formulas:
    """Converts formulas and remembers those it could not."""

    def __init__(self) -> None:
        self.failed: list[str] = []

    def mathml(self, tex: str, display: bool) -> str:
        tex = tex.strip()
        try:
            out = convert(tex, display="block" if display else "inline")
        except Exception:  # noqa: BLE001 - latex2mathml raises many kinds; the formula is reported
            out = ""
        if not out or UNKNOWN.search(out):
            self.failed.append(tex)
            return f"<code>{html.escape(tex)}</code>"
        return out

    def markdown(self, text: str) -> str:
        parts = CODE.split(text)
        for i in range(0, len(parts), 2):  # even parts are outside code
            part = DISPLAY.sub(lambda m: self.mathml(m.group(1), True), parts[i])
            parts[i] = INLINE.sub(lambda m: self.mathml(m.group(1), False), part)
        return "".join(parts)

    def latex_output(self, text: str) -> str:
        tex = text.strip()
        for a, b in (("$$", "$$"), ("$", "$"), ("\\[", "\\]")):
            if tex.startswith(a) and tex.endswith(b) and len(tex) > len(a) + len(b):
                tex = tex[len(a) : -len(b)]
                break
        return self.mathml(tex.replace("\\displaystyle", ""), True)


def render_math(nb: nbformat.NotebookNode) -> tuple[nbformat.NotebookNode, list[str]]:
    """A copy of ``nb`` with every formula as MathML, and the formulas that could not be read."""
    out = copy.deepcopy(nb)
    f = Formulas()
    for cell in out.cells:
        if cell.cell_type == "markdown":
            cell.source = f.markdown(cell.source)
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if "text/latex" in data:
                data["text/html"] = f.latex_output(data.pop("text/latex"))
            if "text/markdown" in data:
                data["text/markdown"] = f.markdown(data["text/markdown"])
    return out, f.failed


def offline_html(nb: nbformat.NotebookNode) -> tuple[str, list[str]]:
    """The page of ``nb`` (executed) with MathML formulas and no network loads."""
    from nbconvert import HTMLExporter

    rendered, failed = render_math(nb)
    exporter = HTMLExporter(template_name="offline", extra_template_basedirs=[str(TEMPLATES)])
    page, _ = exporter.from_notebook_node(rendered)
    return page, failed
