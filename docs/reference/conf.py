"""Sphinx configuration of the API reference (numpydoc docstrings, autosummary).

Build it with ``sphinx-build -b html docs/reference docs/reference/_build``;
``tests/test_docs.py`` builds it on a copy of this folder.
"""

import types

from desim.version import __version__

project = "desim"
author = "the desim developers"
release = version = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.viewcode",
    "numpydoc",
]

autosummary_generate = True
autosummary_imported_members = False
templates_path = ["_templates"]
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_typehints = "none"  # the numpydoc sections carry the types and units
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()
exclude_patterns = ["_build", "_generated/*.tmp"]
html_theme = "alabaster"
html_title = f"desim {release} API"
suppress_warnings = ["autosummary.import_cycle"]


def _skip_foreign(app, what, name, obj, skip, options):
    """Document what desim defines: not classes it imports (cKDTree) or type aliases."""
    if isinstance(obj, types.GenericAlias):
        return True
    module = getattr(obj, "__module__", None)
    if what == "module" and isinstance(obj, type) and module and not module.startswith("desim"):
        return True
    return skip


def setup(app):
    app.connect("autodoc-skip-member", _skip_foreign)
