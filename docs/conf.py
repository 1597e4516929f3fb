"""Sphinx configuration of the taskqp documentation.

The build needs no network: math is rendered by a copy of MathJax 3 shipped in
``_static/mathjax`` (the single ``tex-chtml-full`` bundle and its woff fonts),
and no intersphinx inventories are fetched.
"""

from __future__ import annotations

import sys
import warnings
from importlib import metadata
from pathlib import Path

DOCS = Path(__file__).resolve().parent
# sphinx-autodoc-typehints calls a Sphinx API that Sphinx 9 deprecates: noise in
# the build log, not a problem of these docs.
warnings.filterwarnings("ignore", category=DeprecationWarning, module="sphinx_autodoc_typehints")
# Importable from a source checkout even before `pip install -e .`.
sys.path.insert(0, str(DOCS.parent / "src"))

project = "taskqp"
author = "the taskqp developers"
copyright = "2026, the taskqp developers"
try:
    release = metadata.version("taskqp")
except metadata.PackageNotFoundError:
    release = "0.1.0"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx_autodoc_typehints",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]

# Offline MathJax: a path relative to html_static_path.
mathjax_path = "mathjax/tex-chtml-full.js"
mathjax3_config = {"chtml": {"displayAlign": "center"}}

templates_path: list[str] = []
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
html_static_path = ["_static"]
html_theme = "furo"
html_title = f"taskqp {release}"

# Equations are numbered per page and referenced with :eq:.
math_number_all = False
math_eqref_format = "({number})"

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
typehints_use_signature = False
typehints_use_signature_return = False
always_document_param_types = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
# Formulations document their keyword options under "Options:".
napoleon_custom_sections = [("Options", "params_style")]

# The tutorials are Python files included by literalinclude, not pages.
source_suffix = {".rst": "restructuredtext"}
