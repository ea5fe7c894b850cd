"""Sphinx configuration of Salacia's documentation (Markdown pages through MyST-Parser).

Build (no network; warnings are errors, as in CI):

    .venv/bin/pip install -e '.[docs]'
    .venv/bin/sphinx-build -W --keep-going -b html docs docs/_build/html

The pages generated from the code (the config reference from ``salacia.config``, the
results.nc and summary.json tables, the examples and studies lists) are written into
``docs/_generated/`` at the start of every build by ``docs/_ext/salacia_docs.py`` and
included by the pages that show them; never edit them by hand.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))  # salacia (also installed editable) and the top-level scripts
sys.path.insert(0, str(ROOT / "tools"))  # tools/validation_figures.py

project = "Salacia"
author = "the Salacia developers"
copyright = "the Salacia developers"  # noqa: A001 - Sphinx's name

extensions = [
    "myst_parser",           # the pages are Markdown
    "sphinx.ext.autodoc",    # API reference from the docstrings
    "sphinx.ext.napoleon",   # numpydoc-style sections in those docstrings
    "sphinx.ext.mathjax",    # equations of the theory pages
    "salacia_docs",          # pages generated from the code; docstring markup filter
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store"]

# MyST: $...$ and $$...$$ math, amsmath environments, ::: fences; anchors for ## and ###
# headings so that links such as hull-bem.md#cache resolve (and are checked).
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# autodoc: members in each module's __all__, in source order; numpydoc sections.
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "signature"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False

# No network: no intersphinx, nothing fetched at build time.  MathJax is loaded by the
# reader's browser from Sphinx's default CDN address; to read the pages offline, build with
# SALACIA_MATHJAX_PATH pointing at a local copy, e.g. Debian's libjs-mathjax (MathJax 2):
#   SALACIA_MATHJAX_PATH='file:///usr/share/javascript/mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML'
import os  # noqa: E402

if os.environ.get("SALACIA_MATHJAX_PATH"):
    mathjax_path = os.environ["SALACIA_MATHJAX_PATH"]
    if "MathJax.js" in mathjax_path:
        # MathJax 2: MyST marks its pages tex2jax_ignore and renders only the math elements;
        # tell MathJax 2 so (its v3/v4-style configuration would be ignored)
        myst_update_mathjax = False
        mathjax2_config = {"tex2jax": {"processClass": "math|tex2jax_process|mathjax_process",
                                       "ignoreClass": "tex2jax_ignore|mathjax_ignore"}}

html_theme = "alabaster"
html_title = "Salacia"
html_static_path = ["_static"]
html_css_files = ["salacia.css"]  # wide tables scroll
html_theme_options = {
    "description": "Leg lowering, spudcan impacts and the start of hull lifting of a jack-up "
                   "wind turbine installation vessel",
    "fixed_sidebar": True,
    "page_width": "1180px",
    "sidebar_width": "260px",
    "body_max_width": "none",
    "show_relbars": True,
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
html_show_sourcelink = False
