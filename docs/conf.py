# Sphinx configuration of the documentation site. The site is built by the `docs` target
# (docs/CMakeLists.txt) from a staging copy of this folder in the build tree, to which the build
# adds the generated reference pages (docs/_ext/stage_site.py); it is not meant to be built from
# this folder directly. The build passes what the pages need in the environment:
#   XSQ_SOURCE_DIR   the repository (links to its files outside docs/ are resolved there)
#   XSQ_DOXYGEN_XML  Doxygen's XML of the C ABI and the plugin ABI (for Breathe)
#   XSQ_VERSION      the release
# and loads the built libxsq for autodoc (XSQ_LIBRARY, PYTHONPATH), as the Python tests do.
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "_ext"))


def _required(name):
    value = os.environ.get(name)
    if not value:
        raise RuntimeError("docs/conf.py: %s is not set; build the site with "
                           "`cmake --build BUILD --target docs` (docs/CMakeLists.txt)" % name)
    return value


project = "libxsq"
author = "the libxsq authors"
copyright = "the libxsq authors, MIT License"
release = version = _required("XSQ_VERSION")

extensions = [
    "myst_parser",
    "breathe",
    "sphinx.ext.autodoc",
    "xsq_site",
]

root_doc = "index"
source_suffix = {".md": "markdown"}
# api/: Doxygen's own main page. _ext/: this configuration's code.
exclude_patterns = ["api", "_ext", "_build"]

myst_heading_anchors = 4
myst_enable_extensions = ["colon_fence", "deflist"]

html_theme = "furo"
html_title = "libxsq %s" % release
html_static_path = []
html_show_sourcelink = False
html_copy_source = False

# Warnings are errors (-W) and every cross-reference must resolve (-n), except the C standard
# types and the Python typing/standard names a signature shows, which have no page here.
nitpicky = True
nitpick_ignore_regex = [
    (r"c:.*", r"(u?int(8|16|32|64)_t|size_t|uintptr_t|bool|FILE|va_list)"),
    (r"py:.*", r"(ctypes|np|numpy|typing|collections\.abc|os)\..*"),
    (r"py:class", r"(optional|callable|array-like|ndarray|NamedTuple|Exception)"),
    # Private bases (xsq.core._Handle) and the standard library's own (concurrent.futures).
    (r"py:.*", r"(.*\._[A-Za-z]\w*|concurrent\.futures\..*)"),
]

# Breathe: the C ABI and the plugin ABI from Doxygen's XML.
breathe_projects = {"xsq": _required("XSQ_DOXYGEN_XML")}
breathe_default_project = "xsq"
breathe_domain_by_extension = {"h": "c"}
breathe_show_include = True

# autodoc: the Python package `xsq`, imported from bindings/python with the built libxsq. Its
# docstrings are prose (no Google or NumPy sections), so sphinx.ext.napoleon is not used: it would
# read a property's "The step count ... (0: never)" as a type and a description.
autodoc_member_order = "bysource"
# The docstrings write `name` for code, as Markdown does: in reStructuredText that is the default
# role, shown as code here (it is cited text otherwise, in italics).
default_role = "code"
autodoc_typehints = "signature"

# xsq_site (docs/_ext/xsq_site.py): links to repository files outside docs/.
xsq_source_dir = _required("XSQ_SOURCE_DIR")
