"""Sphinx configuration of robustpid's documentation site.

Build it from the checkout's root with the ``docs`` extra installed::

    python3 -m sphinx -W --keep-going -n -b html docs build/html

The API pages are generated at build time from the ``__all__`` of every public module of the
package (``_ext/robustpid_docs.py``), and the scripts in ``examples/`` run while the site builds.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # document the checkout's code, not an installed copy
sys.path.insert(0, str(Path(__file__).parent / "_ext"))

import robustpid  # noqa: E402

project = "robustpid"
author = "robustpid developers"
copyright = "robustpid developers, MIT licence"
release = robustpid.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "robustpid_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "**/.ipynb_checkpoints"]
templates_path: list[str] = []

# --- MyST: the guides are Markdown, as the README is --------------------------------------------
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3

# --- autodoc: numpydoc docstrings through napoleon ----------------------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "show-inheritance": True}
autosummary_generate = False  # the API pages are written by robustpid_docs, one per module
napoleon_google_docstring = False
napoleon_numpy_docstring = True
# A numpydoc type is prose ("float in (0, 1]", "sequence of float"), not a reference: render the
# parameter list as a field list whose types are text. The signature's annotations are links.
napoleon_use_param = False
napoleon_use_rtype = False
napoleon_use_ivar = False
# an "Attributes" section reads as "Parameters" does: "a, b : type" names two, with prose types
napoleon_custom_sections = [("Attributes", "params_style")]
python_use_unqualified_type_names = True

# --- warnings: nitpicky, except for names of other projects -------------------------------------
# There is no network at build time, so there is no intersphinx inventory of Python, numpy or
# matplotlib: a reference to one of their names cannot resolve. Only those are ignored; every
# reference to a robustpid name must resolve.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(collections\.abc|typing|types|enum|dataclasses|argparse|threading|signal)\..*"),
    (r"py:.*", r"(numpy|np|numpy\.typing|matplotlib|mujoco|control|scipy)(\..*)?"),
    (r"py:.*", r"(Callable|Sequence|Iterable|Iterator|Mapping|Any|Literal|TypeAlias|NDArray)"),
    (r"py:.*", r"(ArgumentParser|Namespace|Enum|IntEnum|Event|Thread|FrameType|TextIO|Path)"),
    (r"py:.*", r"(pathlib|io|os)\..*"),
]

# --- HTML ---------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"robustpid {release}"
html_static_path: list[str] = []
