"""Sphinx configuration of the fahv documentation (MyST markdown pages, autodoc API pages).

Build: ``sphinx-build -W -b html docs build/docs`` (``tests/test_docs_build.py`` does this
with warnings as errors).

Two small directives keep the site in step with the code without generated files:

- ``{fahv-api} PACKAGE`` documents the package and the modules listed for it in
  :data:`API_MODULES` (one line to extend);
- ``{fahv-examples}`` lists every ``examples/*.py`` with its summary line and its source;
- ``{fahv-parameters}`` tabulates the shipped parameter set with units and sources.
"""

from __future__ import annotations

import ast
import importlib
import re
import sys
from pathlib import Path

from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
if str(ROOT / "src") not in sys.path:
    sys.path.insert(0, str(ROOT / "src"))

import fahv  # noqa: E402

project = "fahv"
author = "fahv developers"
copyright = "the fahv developers"
release = getattr(fahv, "__version__", "")
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "build", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

# numpydoc-style docstrings through napoleon; ivar fields avoid duplicate attribute entries
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True
napoleon_use_rtype = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True

html_theme = "alabaster"
html_title = "fahv documentation"
html_static_path: list[str] = []

#: API pages: package -> its modules documented by ``{fahv-api}``. Add a module here when it is
#: ready (its docstrings build without warnings); a module that is a package's only file (plots,
#: config) has an empty list.
API_MODULES: dict[str, list[str]] = {
    "fahv.vehicle": ["parameters", "forces", "eom", "trim", "linearise", "uncertainty",
                     "envelope", "iosys", "report", "sensors", "actuators", "disturbances"],
    "fahv.fuzzy": ["sets", "system", "kernels"],
    "fahv.control": ["base", "fuzzy_backstepping", "references", "presets", "settings", "model",
                     "observer", "backstepping", "adaptive", "filters",
                     "robust_settings", "robust_kernels", "robust", "state_feedback", "lqr"],
    "fahv.sim": ["scenario", "profiles", "requirements", "run", "loop", "stability",
                 "results", "montecarlo", "linear", "compare"],
    "fahv.noise": [],
    "fahv.compiled_cache": [],
    "fahv.reproduce": [],
    "fahv.realism": [],
    "fahv.plots": [],
    "fahv.config": [],
    "fahv.design_check": [],   # documented on docs/robust.md
    "fahv.compare_report": [],
}


def api_modules(package: str) -> list[str]:
    """The package followed by its listed modules."""
    return [package] + [f"{package}.{m}" for m in API_MODULES[package]]


class ApiDirective(SphinxDirective):
    """``{fahv-api} fahv.vehicle``: the package docstring, then each module with its members."""

    required_arguments = 1

    def run(self):
        package = self.arguments[0]
        modules = api_modules(package)
        lines = []
        for name in modules:
            is_package = name == package and hasattr(importlib.import_module(name), "__path__")
            if name != package:
                lines += [f"## `{name}`", ""]
            lines += ["```{eval-rst}", f".. automodule:: {name}"]
            # a package re-exports its modules' names: document them once, in their module
            lines += ["   :no-members:" if is_package else "   :members:", "```", ""]
        node = self._container()
        self.state.nested_parse(StringList(lines), self.content_offset, node, match_titles=True)
        return node.children

    @staticmethod
    def _container():
        from docutils import nodes

        return nodes.section()


def _summary(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    return doc.strip().split("\n\n")[0].replace("\n", " ") if doc else ""


class ExamplesDirective(SphinxDirective):
    """``{fahv-examples}``: one section per ``examples/*.py``: summary line and full source."""

    def run(self):
        lines = []
        for path in sorted((ROOT / "examples").glob("*.py")):
            self.env.note_dependency(str(path))
            lines += [f"## `{path.name}`", "", _summary(path), "",
                      f"Run: `python examples/{path.name}`", "",
                      f"```{{literalinclude}} /../examples/{path.name}", ":language: python",
                      "```", ""]
        node = ApiDirective._container()
        self.state.nested_parse(StringList(lines), self.content_offset, node, match_titles=True)
        return node.children


#: Where each coefficient of the shipped set comes from (docs/provenance.md).
_LITERATURE = {"m", "Iyy", "zeta", "omega"}
_CANARD = {"CL_dc", "CD_dc2", "CD_dc", "CM_dc"}
_CONSTANT = {"g"}


def _source_class(name: str) -> str:
    if name in _LITERATURE:
        return "literature value, not checked against the primary table"
    if name in _CANARD:
        return "**SUBSTITUTE** canard"
    if name.endswith("_eta") or name.startswith("N_"):
        return "**SUBSTITUTE** flexible coupling"
    if name in _CONSTANT:
        return "standard gravity"
    return "public curve-fit set"


def _fmt_value(v) -> str:
    if isinstance(v, tuple):
        if len(v) == 9:
            return "; ".join(", ".join(f"{x:g}" for x in v[3 * i:3 * i + 3]) for i in range(3))
        return ", ".join(f"{x:g}" for x in v)
    return f"{v:g}"


class ParametersDirective(SphinxDirective):
    """``{fahv-parameters}``: every coefficient of the shipped set with value, unit and source,
    read from ``src/fahv/data/fahv-parameters.toml`` at build time."""

    def run(self):
        from fahv.vehicle.parameters import _SCHEMA, default_parameters

        params = default_parameters()
        self.env.note_dependency(str(ROOT / "src" / "fahv" / "data" / "fahv-parameters.toml"))
        lines = ["| group | name | value | unit | source |", "| --- | --- | --- | --- | --- |"]
        for group, name, _n, _bound, unit in _SCHEMA:
            lines.append(f"| `{group}` | `{name}` | {_fmt_value(params[name])} | {unit} | "
                         f"{_source_class(name)} |")
        lines += ["", "The provenance texts stored in the file (`[provenance]`):", "",
                  "| group | provenance |", "| --- | --- |"]
        for group, text in params.provenance.items():
            lines.append(f"| `{group}` | {text} |")
        node = ApiDirective._container()
        self.state.nested_parse(StringList(lines), self.content_offset, node)
        return node.children


_ABS = re.compile(r"(?<![\\`])\|(\S(?:[^|\n`]*\S)?)\|(?![\w`])")


def escape_absolute_values(app, what, name, obj, options, lines):
    """Docstrings write absolute values as ``|e_h|``; reStructuredText would read a substitution
    reference. Escape the bars so they print as written."""
    for i, line in enumerate(lines):
        if "|" in line and not line.lstrip().startswith(("| ", "+-", "+=")):
            lines[i] = _ABS.sub(r"\\|\1\\|", line)


def setup(app):
    app.connect("autodoc-process-docstring", escape_absolute_values)
    app.add_directive("fahv-api", ApiDirective)
    app.add_directive("fahv-examples", ExamplesDirective)
    app.add_directive("fahv-parameters", ParametersDirective)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
