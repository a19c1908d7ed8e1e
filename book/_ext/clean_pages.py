"""Sphinx extension: two fixes that keep the book's pages free of console errors.

The browser check (``tests/test_browser.py``) fails on any console error; with the
pinned theme stack (Sphinx 7.4.7, sphinx-book-theme 1.3.0, pydata-sphinx-theme 0.17.1,
sphinx-thebe 0.3.1, sphinx-togglebutton) every page logged two:

- ``Got invalid theme mode: . Resetting to auto.``: the theme's inline script reads
  the colour mode from ``localStorage`` and falls back to the page context's
  ``default_mode`` (``html_context``), empty unless set; a first-time reader has
  nothing stored.  This extension sets ``default_mode`` to ``"auto"`` (follow the
  system), what the theme resets to anyway, unless ``html_context`` sets it.
- ``Identifier 'THEBE_JS_URL' has already been declared``: the inline scripts that
  extensions add after the HTML builder exists (sphinx-thebe's configuration,
  sphinx-togglebutton's selector) reach the page twice: once from the registry, with
  the file name ``""``, and once added to the builder directly, with the file name
  ``None``, so Sphinx's own de-duplication misses them.  This extension drops the
  repeated ``<script>`` entries (same file or none, same attributes) from each
  page's script list, keeping the first of each and the order.

Register it in ``_config.yml``::

    sphinx:
      local_extensions:
        clean_pages: book/_ext
"""

from __future__ import annotations

__version__ = "1.0"


def _clean(app, pagename, templatename, context, doctree) -> None:
    if not context.get("default_mode"):
        context["default_mode"] = "auto"
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, unique = set(), []
    for js in scripts:
        key = (getattr(js, "filename", js) or "", tuple(sorted(getattr(js, "attributes", {}).items())))
        if key not in seen:
            seen.add(key)
            unique.append(js)
    scripts[:] = unique


def setup(app):
    """Register the extension (see the module docstring)."""
    app.connect("html-page-context", _clean, priority=900)
    return {"version": __version__, "parallel_read_safe": True, "parallel_write_safe": True}
