"""Sphinx configuration of the armcontrol documentation site.

Build it with ``python -m sphinx -W --keep-going -b html docs build/docs`` (what CI runs).
The Markdown pages are read by MyST; the API reference is autodoc on the NumPy-style
docstrings, read by napoleon.
"""

from __future__ import annotations

import armcontrol

project = "armcontrol"
author = "armcontrol developers"
copyright = "armcontrol developers"
version = release = armcontrol.__version__

extensions = [
    "myst_parser",  # the Markdown pages of docs/
    "sphinx.ext.autodoc",  # the API reference, from the docstrings
    "sphinx.ext.napoleon",  # NumPy-style Parameters / Returns / Raises sections
    "sphinx.ext.mathjax",  # :math: roles in docstrings
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]

# Markdown: `page.md#a-heading` links resolve to headings down to level 3.
myst_heading_anchors = 3

napoleon_google_docstring = False
napoleon_numpy_docstring = True
# the type lines carry units in brackets ("float, > 0 [1/s²]"): show them as written
napoleon_preprocess_types = False
napoleon_use_rtype = False

autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_member_order = "bysource"
# Signatures show names and defaults only: every parameter's type (with its unit) is in the
# docstring, and the annotations expand to long NumPy typing unions.
autodoc_typehints = "none"
autodoc_preserve_defaults = True

html_theme = "furo"
html_title = f"armcontrol {release}"
