"""Sphinx configuration of the documentation site.

Build it from the repository root (README.md, "Documentation"; CI runs the same command)::

    .venv/bin/pip install -q '.[docs]'
    .venv/bin/sphinx-build -E -W --keep-going -b html docs build/site

``-E`` reads every page afresh, so that ``-W`` sees the warnings of unchanged pages too.

The Markdown pages of ``docs/`` are read by myst-parser (README.md is the landing page, pulled
in by ``index.md``), the API reference is generated from the numpydoc docstrings (autosummary
writes its stub pages into ``docs/api/generated/``, which git ignores), and the tutorials in
``docs/tutorials/`` are executed by myst-nb on every build (they are committed without
outputs). The ``reach`` extra (JAX) is not needed: ``intuitive_control.reach`` imports JAX only
when a tube is computed.
"""

from __future__ import annotations

import enum
import importlib
import itertools
import pkgutil
import re
import shutil
from pathlib import Path

import intuitive_control

project = "intuitive-control"
author = "the intuitive-control authors"
copyright = "the intuitive-control authors, MIT License"
release = version = intuitive_control.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",  # registers myst-parser for the .md pages and executes the .ipynb tutorials
]

# The pages: every Markdown file of docs/ (report/index.md is the generated report of
# ``icf reproduce``; its figures are copied as they are, nothing is recomputed).
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
templates_path = ["_templates"]

# Markdown (myst-parser).
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3

# Notebooks (myst-nb): run on every build; a cell that raises fails the build.
nb_execution_mode = "force"
nb_execution_timeout = 180
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

# API reference: autosummary writes one page per public name from its numpydoc docstring, into
# api/generated/, made afresh on every build (a stub of a name since removed would be an orphan).
shutil.rmtree(Path(__file__).parent / "api" / "generated", ignore_errors=True)
autosummary_generate = True
autodoc_typehints = "none"  # the numpydoc sections carry the types
numpydoc_show_class_members = False  # the class template lists the members itself
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True

html_theme = "furo"
html_title = f"intuitive-control {release}"
html_static_path: list[str] = []

_LOCAL_LINK = re.compile(r"\]\((?!https?:|mailto:|#|/|docs/)([^)\s]+)\)")


def _readme_links(app, relative_path, parent_docname, content):
    """README.md's links are relative to the repository root; the landing page includes it
    from ``docs/``. ``:relative-docs: docs/`` maps its links to the pages; this maps the
    others (``examples/my-rig.toml``) one folder up, to the repository's files."""
    if Path(relative_path).name == "README.md":
        content[0] = _LOCAL_LINK.sub(r"](../\1)", content[0])


def _show_enum_members(app, what, name, obj, skip, options):
    """List an enumeration's members (``Stage.STABILIZE``, ...) although they have no docstring."""
    if isinstance(obj, enum.Enum):
        return False
    return None


def _constant_doc(app, what, name, obj, options, lines):
    """A constant re-exported by a package (``intuitive_control.reach.ACCURACIES``) has its
    ``#:`` comment where it is defined; autodoc looks only in the package's ``__init__`` and
    would show the docstring of its type (``str``, ``tuple``) instead."""
    if what not in ("data", "attribute") or " ".join(lines).split() != (
        (type(obj).__doc__ or "").split()
    ):
        return
    from sphinx.pycode import ModuleAnalyzer

    package, _, attr = name.rpartition(".")
    root = importlib.import_module(package)
    submodules = pkgutil.iter_modules(getattr(root, "__path__", []), package + ".")
    for module in itertools.chain([root], (importlib.import_module(m.name) for m in submodules)):
        if getattr(module, attr, None) is not obj:
            continue
        docs = ModuleAnalyzer.for_module(module.__name__).find_attr_docs()
        if ("", attr) in docs:
            lines[:] = list(docs[("", attr)])
            return


def setup(app):
    app.connect("include-read", _readme_links)
    app.connect("autodoc-skip-member", _show_enum_members)
    app.connect("autodoc-process-docstring", _constant_doc, priority=100)  # before numpydoc
