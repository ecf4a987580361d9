"""Sphinx extension of the libxsq site (docs/conf.py).

- ``confkey``: a configuration key as an object of the site (``{confkey}`xsq.delta```, the
  directive of the generated key reference), so the search finds a key by its name and every key
  has its own anchor.
- Links from a page to a file of the repository outside docs/ (``[script](../tests/x.sh)``,
  written relative to the page as on GitHub) become links to a copy of that file on the site,
  ``_repo/<path>``, or to its page when the site renders it (stage_site.REPOSITORY_PAGES); a
  link to a file that does not exist, to a folder or to an anchor inside such a file stays an
  unresolved reference, which the build's -W makes an error.
- Debian's furo (2022.12.07+dfsg) ships furo.js unbundled: it begins with
  ``import Gumshoe from "./gumshoe-patched.js"``, which a classic <script> cannot run ("Uncaught
  SyntaxError: Cannot use import statement outside a module": no scroll spy, no theme toggle).
  After the build, the site's copy becomes the bundle upstream's build makes: gumshoe's UMD
  script (which defines window.Gumshoe) followed by furo.js without its import line. Its furo.css
  begins with ``@import url(/javascript/normalize.css/normalize.css)``, a path of a web server
  with Debian's javascript-common, missing on any other: the site gets its own copy of Debian's
  normalize.css (a dependency of furo) beside furo.css. A furo without these is left alone.
- A section index's ``*`` glob that matches no page yet (a section whose pages are still to be
  written) is not a warning; any other unmatched glob still is.
"""

import logging
import os
import shutil

from docutils import nodes
from sphinx.util import logging as sphinx_logging
from sphinx.util.nodes import make_refnode
from sphinx.util.osutil import relative_uri

from stage_site import REPOSITORY_PAGES

logger = sphinx_logging.getLogger(__name__)

REPO_PREFIX = "_repo"


def _repository_file(app, refdoc, target):
    """The path, relative to the repository, of the file outside docs/ that `target` (a link
    written in page `refdoc`) names, or None when it names none."""
    if "://" in target or target.startswith(("mailto:", "#")):
        return None
    root = os.path.realpath(app.config.xsq_source_dir)
    docs = os.path.join(root, "docs")
    page_dir = os.path.dirname(os.path.join(docs, refdoc))
    path = os.path.realpath(os.path.join(page_dir, target.split("#", 1)[0]))
    if not path.startswith(root + os.sep) or path == docs or path.startswith(docs + os.sep):
        return None
    return os.path.relpath(path, root)


def _resolve_repository_link(app, env, node, contnode):
    target = node.get("reftarget", "")
    refdoc = node.get("refdoc")
    if not refdoc or node.get("refdomain") not in (None, "") or not target:
        return None
    rel = _repository_file(app, refdoc, target)
    if rel is None:
        return None
    source = os.path.join(app.config.xsq_source_dir, rel)
    page = REPOSITORY_PAGES.get(rel.replace(os.sep, "/"))
    if page is not None and "#" not in target:
        return make_refnode(app.builder, refdoc, os.path.splitext(page)[0], "", contnode)
    if "#" in target:
        logger.warning("link to a section of %s, a repository file outside docs/: the site cannot "
                       "check it; link the file itself or a page of the site", rel,
                       location=node)
        return None
    if os.path.isdir(source):
        logger.warning("link to the folder %s: link one of its files or a page of the site, or "
                       "write the path as code", rel, location=node)
        return None
    if not os.path.isfile(source):
        logger.warning("link to %s: no such file in the repository", rel, location=node)
        return None
    copy = os.path.join(app.outdir, REPO_PREFIX, rel)
    os.makedirs(os.path.dirname(copy), exist_ok=True)
    shutil.copyfile(source, copy)
    uri = relative_uri(app.builder.get_target_uri(refdoc),
                       REPO_PREFIX + "/" + rel.replace(os.sep, "/"))
    ref = nodes.reference("", "", internal=False, refuri=uri, classes=["xsq-repository-file"])
    ref["reftitle"] = rel
    ref.append(contnode)
    return ref


class _EmptySectionGlob(logging.Filter):
    """Drops 'toctree glob pattern '*' didn't match any documents' for a section's index page."""

    def filter(self, record):
        message = record.getMessage()
        if "toctree glob pattern '*' didn't match any documents" not in message:
            return True
        location = getattr(record, "location", None)
        if isinstance(location, tuple):
            location = location[0]
        if isinstance(location, str):
            where = location
        else:  # a node: its source is the page's file
            where = os.path.splitext(getattr(location, "source", None) or "")[0]
        docname = where.replace(os.sep, "/")
        return not docname.endswith("/index")


def _install_filter(app):
    for handler in logging.getLogger(sphinx_logging.NAMESPACE).handlers:
        # First, before Sphinx's own filters count the warning.
        handler.filters.insert(0, _EmptySectionGlob())


FURO_IMPORT = 'import Gumshoe from "./gumshoe-patched.js";'
NORMALIZE_IMPORT = "@import url(/javascript/normalize.css/normalize.css);"
NORMALIZE_CSS = "/usr/share/javascript/normalize.css/normalize.css"


def _repair_debian_furo(app, exception):
    if exception is not None or app.builder.format != "html" or app.config.html_theme != "furo":
        return
    _bundle_furo_js(app)
    _localise_normalize_css(app)


def _localise_normalize_css(app):
    css = os.path.join(app.outdir, "_static", "styles", "furo.css")
    if not os.path.isfile(css):
        return
    with open(css, encoding="utf-8") as f:
        text = f.read()
    if not text.startswith(NORMALIZE_IMPORT):
        return
    if not os.path.isfile(NORMALIZE_CSS):
        logger.warning("furo.css imports %s, which is missing (apt-get install node-normalize.css)",
                       NORMALIZE_CSS)
        return
    shutil.copyfile(NORMALIZE_CSS, os.path.join(os.path.dirname(css), "normalize.css"))
    with open(css, "w", encoding="utf-8") as f:
        f.write("@import url(normalize.css);" + text[len(NORMALIZE_IMPORT):])


def _bundle_furo_js(app):
    script = os.path.join(app.outdir, "_static", "scripts", "furo.js")
    gumshoe = os.path.join(os.path.dirname(script), "gumshoe-patched.js")
    if not (os.path.isfile(script) and os.path.isfile(gumshoe)):
        return
    with open(script, encoding="utf-8") as f:
        text = f.read()
    first, _, rest = text.partition("\n")
    if first.strip() != FURO_IMPORT:
        return
    with open(gumshoe, encoding="utf-8") as f:
        bundle = f.read()
    with open(script, "w", encoding="utf-8") as f:
        f.write("/* furo.js with gumshoe-patched.js bundled in (docs/_ext/xsq_site.py). */\n")
        f.write(bundle.rstrip("\n") + ";\n" + rest)


def setup(app):
    app.add_config_value("xsq_source_dir", None, "env")
    app.add_object_type("confkey", "confkey", indextemplate="pair: %s; configuration key",
                        objname="configuration key")
    app.connect("missing-reference", _resolve_repository_link)
    app.connect("builder-inited", _install_filter)
    app.connect("build-finished", _repair_debian_furo)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
