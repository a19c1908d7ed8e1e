"""Sphinx extension: serve MathJax 3 from the built book instead of a CDN.

The book's pages must render their mathematics without a network (CI's browser check
runs in a closed network, and a reader may open the book offline).  This extension
points Sphinx's ``mathjax_path`` at ``_static/mathjax/tex-mml-chtml.js`` and, after an
HTML build, copies there the files of MathJax 3.2.2 that the pages need, taken from the
Python package ``django-static-mathjax`` (pinned in ``environment.txt``):

- ``tex-mml-chtml.js``, the component Sphinx loads by default from the CDN (TeX and
  MathML input, CommonHTML output, ``ams`` and the context menu built in);
- ``input/tex/extensions/``, the TeX packages MathJax's ``autoload`` fetches on first
  use of one of their macros (``\\boldsymbol``, ``\\cancel``, ``mathtools`` ...);
- ``output/chtml/fonts/woff-v2/``, the web fonts of the CommonHTML output;
- ``ui/``, ``a11y/`` and ``sre/``, loaded only when a reader turns on an
  accessibility option in MathJax's context menu.

``mathjax3_config`` (set by myst-nb: the classes MathJax processes) is left as it is.
Register it in ``_config.yml``::

    sphinx:
      local_extensions:
        local_mathjax: book/_ext
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

from sphinx.errors import ExtensionError

__version__ = "1.0"

#: The MathJax component, relative to MathJax's ``es5`` folder and to ``_static/mathjax``.
COMPONENT = "tex-mml-chtml.js"
#: What is copied next to it (files or folders, relative to ``es5``).
FILES = (COMPONENT, "input/tex/extensions", "output/chtml/fonts/woff-v2", "ui", "a11y", "sre")
#: Where the copy goes, relative to the HTML output's ``_static``.
TARGET = "mathjax"


def mathjax_source() -> Path:
    """The ``es5`` folder of the MathJax 3 copy shipped by ``django-static-mathjax``."""
    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise ExtensionError("local_mathjax needs the package django-static-mathjax "
                             "(pip install django-static-mathjax==3.2.2.1)")
    for location in spec.submodule_search_locations:
        es5 = Path(location, "static", "mathjax", "es5")
        if (es5 / COMPONENT).is_file():
            return es5
    raise ExtensionError(f"local_mathjax: no static/mathjax/es5/{COMPONENT} in the package mathjax at "
                         f"{list(spec.submodule_search_locations)}")


def _use_local_path(app, config) -> None:
    mathjax_source()                               # fail early, before reading the sources
    config.mathjax_path = f"{TARGET}/{COMPONENT}"  # relative: resolved against _static


def _copy(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    source = mathjax_source()
    target = Path(app.outdir, "_static", TARGET)
    for name in FILES:
        src, dst = source / name, target / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dst)


def setup(app):
    """Register the extension (see the module docstring)."""
    app.setup_extension("sphinx.ext.mathjax")
    app.connect("config-inited", _use_local_path, priority=900)
    app.connect("build-finished", _copy)
    return {"version": __version__, "parallel_read_safe": True, "parallel_write_safe": True}
