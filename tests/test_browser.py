"""Real-browser check of the HTML book: every page opens cleanly in headless Chromium.

The module builds the book from the working tree into a temporary directory
(``jupyter-book build . --path-output TMP -W -n --keep-going``, about 10 s: the
build renders the committed outputs, it executes nothing), serves it on 127.0.0.1
and opens every page of ``_toc.yml``, plus ``genindex.html`` and a search, in
headless Chromium driven by Playwright.  A page fails on

- a console message of level error, or an uncaught JavaScript exception;
- a failed request, an HTTP status >= 400, or any request that leaves 127.0.0.1
  (the book must be self-contained: CI's network is closed, and a request that
  succeeds on a connected machine would hide that);
- an ``<img>`` that did not decode (``naturalWidth == 0``);
- mathematics left unrendered: ``MathJax.startup.promise`` not resolving, a math
  node (``.math``) without exactly one ``mjx-container``, TeX delimiters left in its
  text, a MathJax error (``mjx-merror``), or TeX (``$...$``, ``$$``, ``\\(``,
  ``\\[``, ``\\begin{``) in the page's text outside math and code, such as a
  bibliography entry whose ``$^t$`` no tool converts.

A full-page screenshot of each page goes to ``_build/browser/NN_page.png`` (NN the
reading order), CI's artifact.  The book is always built afresh rather than reusing
``_build/html``: CI runs ``pytest`` before its own book build, and a build left over
from older sources could hide a broken page; the build costs less than the pages.

Chromium is Debian's ``chromium`` (``apt-get install -y chromium``; ``.ci/run``
installs it when missing); set ``TSOMPC_CHROMIUM`` to use another binary.  Without
it the tests fail, they do not skip.
"""

from __future__ import annotations

import base64
import functools
import http.server
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pytest

from tsompc._book.notebooks import toc_files

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "_build" / "browser"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage"]
VIEWPORT = {"width": 1280, "height": 900}
TIMEOUT_MS = 30_000


def _pages() -> list[tuple[str, str]]:
    """``(screenshot name, URL path)`` of every page checked, in reading order."""
    docs = toc_files(ROOT / "_toc.yml")
    pages = []
    for i, doc in enumerate(docs):
        stem = re.sub(r"^\d+_", "", Path(doc).name)
        pages.append((f"{i:02d}_{stem}", f"{doc}.html"))
    n = len(docs)
    pages.append((f"{n:02d}_genindex", "genindex.html"))
    pages.append((f"{n + 1:02d}_search", "search.html?q=MPC"))
    return pages


PAGES = _pages()


def _chromium() -> str:
    candidates = [os.environ.get("TSOMPC_CHROMIUM"), shutil.which("chromium"), "/usr/bin/chromium",
                  shutil.which("chromium-browser")]
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return c
    pytest.fail("the browser check needs Chromium, not found on PATH: install it with "
                "`apt-get update && apt-get install -y chromium` (Debian/Ubuntu; .ci/run does this), "
                "or set TSOMPC_CHROMIUM to a Chromium binary", pytrace=False)


def _jupyter_book() -> list[str]:
    exe = Path(sys.executable).with_name("jupyter-book")
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("jupyter-book")
    if found is None:
        pytest.fail("jupyter-book is not installed: pip install -r environment.txt", pytrace=False)
    return [found]


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):
        pass


@pytest.fixture(scope="module")
def site():
    """Build the book into a temporary directory and serve it; yield the base URL."""
    chromium = _chromium()                       # fail before the build if there is no browser
    with tempfile.TemporaryDirectory(prefix="tsompc-book-") as tmp:
        done = subprocess.run([*_jupyter_book(), "build", str(ROOT), "--path-output", tmp, "-W", "-n",
                               "--keep-going"], capture_output=True, text=True, cwd=ROOT, timeout=600, check=False)
        html = Path(tmp, "_build", "html")
        if done.returncode != 0 or not (html / "index.html").is_file():
            pytest.fail(f"the book build failed (exit {done.returncode}):\n{done.stdout[-3000:]}\n"
                        f"{done.stderr[-3000:]}", pytrace=False)
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                                 functools.partial(_QuietHandler, directory=str(html)))
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        for old in ARTIFACTS.glob("*.png"):
            old.unlink()
        try:
            yield {"url": f"http://127.0.0.1:{server.server_address[1]}/", "html": html, "chromium": chromium}
        finally:
            server.shutdown()
            server.server_close()


@pytest.fixture(scope="module")
def browser(site):
    """One headless Chromium with one context (a fresh, empty profile) for every page.

    The pages share the context's HTTP cache, as a reader's visits do.  Yields
    ``(context, problems)``: every request that leaves the book is aborted and
    appended to ``problems``, the list :func:`_visit` fills and empties.
    """
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=site["chromium"], args=FLAGS, headless=True)
        context = b.new_context(viewport=VIEWPORT, service_workers="block")
        problems = []
        base = site["url"]

        def route(r):
            if r.request.url.startswith(base) or r.request.url.startswith("data:"):
                r.continue_()
            else:
                problems.append(f"request leaves the book: {r.request.url}")
                r.abort()

        context.route("**/*", route)
        try:
            yield context, problems
        finally:
            context.close()
            b.close()


def test_mathjax_is_served_locally(site):
    """The pages load MathJax from the book's own _static, not from a CDN."""
    assert (site["html"] / "_static" / "mathjax" / "tex-mml-chtml.js").is_file()
    assert (site["html"] / "_static" / "mathjax" / "output" / "chtml" / "fonts" / "woff-v2").is_dir()
    page = (site["html"] / PAGES[1][1]).read_text(encoding="utf-8")
    assert "_static/mathjax/tex-mml-chtml.js" in page
    assert "cdn.jsdelivr.net" not in page


_MATH_REPORT = r"""async () => {
  // TeX delimiters: $$, \(, \[, \begin{, or $...$ around something
  const TEX = /\$\$|\\\(|\\\[|\\begin\{|\$[^$\s][^$]*\$/;
  const nodes = Array.from(document.querySelectorAll(".math"));
  const problems = [];
  if (nodes.length > 0 && !(window.MathJax && MathJax.startup && MathJax.startup.promise))
    return {nodes: nodes.length, problems: ["MathJax did not load, math left as TeX source"]};
  if (nodes.length > 0) {
    const timeout = new Promise((_, reject) => setTimeout(() => reject(new Error("timeout")), 20000));
    try { await Promise.race([MathJax.startup.promise, timeout]); }
    catch (e) { return {nodes: nodes.length, problems: ["MathJax.startup.promise: " + e]}; }
  }
  nodes.forEach((node, i) => {
    const n = node.querySelectorAll("mjx-container").length;
    const rest = node.cloneNode(true);
    rest.querySelectorAll("mjx-container, .eqno, .headerlink").forEach(e => e.remove());
    const text = rest.textContent;
    const where = `math node ${i} (${node.id || node.tagName.toLowerCase()})`;
    if (n !== 1) problems.push(`${where}: ${n} mjx-container, expected 1: ${node.textContent.slice(0, 80)}`);
    if (TEX.test(text)) problems.push(`${where}: TeX left: ${text.slice(0, 80)}`);
    node.querySelectorAll("mjx-merror").forEach(e =>
      problems.push(`${where}: MathJax error: ${e.getAttribute("data-mjx-error") || e.textContent}`));
  });
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT, {acceptNode: n =>
    // #search-results: Sphinx's search shows plain-text excerpts of the sources, where math is never typeset
    n.parentElement.closest("pre, code, script, style, textarea, mjx-container, .math, .highlight, #search-results") ?
      NodeFilter.FILTER_REJECT : NodeFilter.FILTER_ACCEPT});
  while (walker.nextNode()) {
    const text = walker.currentNode.textContent;
    const m = text.match(TEX);
    if (m) problems.push(`TeX left in the text: ...${text.slice(Math.max(0, m.index - 50), m.index + 50)}...`);
  }
  return {nodes: nodes.length, problems: problems};
}"""

_IMAGE_REPORT = """async () => {
  const images = Array.from(document.images);
  images.forEach(img => { img.loading = "eager"; });
  await Promise.all(images.map(img => img.decode().catch(() => null)));
  await document.fonts.ready;
  return images.filter(img => img.naturalWidth === 0).map(img => img.getAttribute("src") || "(no src)");
}"""


def _screenshot(page, path: Path) -> None:
    """Full-page PNG, by Chromium's DevTools call with its fast PNG encoder (about a third
    faster than Playwright's ``full_page=True`` on this book's long pages)."""
    width, height = page.evaluate("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]")
    cdp = page.context.new_cdp_session(page)
    try:
        shot = cdp.send("Page.captureScreenshot", {
            "format": "png", "captureBeyondViewport": True, "optimizeForSpeed": True,
            "clip": {"x": 0, "y": 0, "width": width, "height": height, "scale": 1}})
    finally:
        cdp.detach()
    path.write_bytes(base64.b64decode(shot["data"]))


def _visit(browser, base: str, path: str, screenshot: Path | None = None) -> list[str]:
    """Open ``base + path`` and return its problems (see the module docstring); screenshot it."""
    context, problems = browser
    problems.clear()
    page = context.new_page()
    page.on("console", lambda m: m.type == "error" and problems.append(f"console error: {m.text} "
                                                                       f"({m.location.get('url', '')})"))
    page.on("pageerror", lambda e: problems.append(f"JavaScript exception: {e}"))
    page.on("requestfailed", lambda r: r.url.startswith(base) and problems.append(
        f"request failed: {r.url} ({r.failure})"))
    page.on("response", lambda r: r.status >= 400 and problems.append(f"HTTP {r.status}: {r.url}"))
    try:
        response = page.goto(base + path, wait_until="load", timeout=TIMEOUT_MS)
        if response is None or not response.ok:
            problems.append(f"HTTP {response and response.status}: {base + path}")
        problems += page.evaluate(_MATH_REPORT)["problems"]
        problems += [f"image did not load: {src}" for src in page.evaluate(_IMAGE_REPORT)]
        if path.startswith("search.html"):
            page.wait_for_selector("#search-results p.search-summary", timeout=TIMEOUT_MS)
            if page.locator("#search-results ul.search li").count() == 0:
                problems.append(f"the search {path} found nothing")
        if screenshot is not None:
            _screenshot(page, screenshot)
    finally:
        page.close()
    found = list(problems)
    problems.clear()
    return found


@pytest.mark.parametrize("name,path", PAGES, ids=[name for name, _ in PAGES])
def test_page_renders_cleanly(site, browser, name, path):
    """The page loads without errors, its images decode and its math is typeset; screenshot it."""
    problems = _visit(browser, site["url"], path, ARTIFACTS / f"{name}.png")
    assert not problems, f"{path}:\n" + "\n".join(problems)


_BROKEN = r"""<!DOCTYPE html>
<html><head><title>broken</title>
<script>window.MathJax = {"options": {"processHtmlClass": "math"}}</script>
<script defer src="_static/mathjax/tex-mml-chtml.js"></script></head>
<body>
<p><span class="math">\(x^2\)</span> <span class="math">\(\frac{1}\)</span> <span class="math">\(z</span></p>
<p class="tex2jax_ignore">a solver using LDL$^t$ updates</p>
<img src="missing.png" alt="missing"> <img src="https://example.invalid/x.png" alt="external">
<script>console.error("boom")</script>
</body></html>
"""

_NO_MATHJAX = r"""<!DOCTYPE html>
<html><head><title>no MathJax</title></head><body><div class="math">\[x\]</div></body></html>
"""


def test_the_check_catches_broken_pages(site, browser):
    """Negative control: pages with each kind of fault make the check report that fault."""
    (site["html"] / "_broken.html").write_text(_BROKEN, encoding="utf-8")
    (site["html"] / "_no_mathjax.html").write_text(_NO_MATHJAX, encoding="utf-8")
    text = "\n".join(_visit(browser, site["url"], "_broken.html"))
    for fault in ["console error: boom", "HTTP 404: " + site["url"] + "missing.png",
                  "request leaves the book: https://example.invalid/x.png", "image did not load: missing.png",
                  "image did not load: https://example.invalid/x.png", "math node 1 (span): MathJax error",
                  "math node 2 (span): 0 mjx-container", "TeX left in the text: ...a solver using LDL$^t$ updates...", "math node 2 (span): TeX left: \\(z"]:
        assert fault in text, f"{fault!r} not reported in:\n{text}"
    assert "math node 0" not in text
    assert _visit(browser, site["url"], "_no_mathjax.html") == ["MathJax did not load, math left as TeX source"]
