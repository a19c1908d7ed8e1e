"""Real-browser check of the interactive path: the chapters with sliders, run in JupyterLab.

As a reader re-executing a chapter would (README, "Read a chapter interactively"): one
JupyterLab server on 127.0.0.1 (a random free port, a random token) over a temporary
copy of ``book/`` (the committed notebooks are never opened, so JupyterLab can save
nothing over them; autosave is off as well), and headless Chromium driven by
Playwright.  For ``book/02_mpc.ipynb`` and ``book/04_measures.ipynb`` in turn the test

- opens the notebook and runs all cells (Run > Run All Cells), and fails on an error
  output, a stream to stderr, or an uncaught JavaScript exception;
- checks that jupyterlab-myst rendered the MyST markup: no raw ``{cite}``, ``{eq}``,
  ``{numref}``, ``{ref}`` roles nor ``(label)=`` targets left in the rendered text,
  and the citations and equation references became links;
- types a value into one slider's readout ("Try the weights": Q2; "Try the gains":
  kd1, a lightly damped design that changes the y-range), and checks that the figure
  and the metrics table change, that the table is the one of a fresh
  :func:`tsompc.explore.explore` of that design and that the new PNG is a fresh
  :func:`tsompc.explore.draw_step` of it (same pixels up to the few where the curves
  cross the spines);
- measures the latency from the input event (the Enter key on the readout) to the new
  image decoded in the page, and prints it (``-s`` shows it; ``JUPYTERLAB_LATENCY``
  in the report).

The server and its kernels are stopped by their PIDs at the end.  Chromium is found
as in ``tests/test_browser.py`` (``TSOMPC_CHROMIUM``, else Debian's ``chromium``);
without it the test fails, it does not skip.  About 40 s on two cores once numba's
cache is warm (the first Run All after a fresh clone compiles it, see the README).
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import os
import re
import secrets
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from test_browser import FLAGS, _chromium

ROOT = Path(__file__).resolve().parents[1]
VIEWPORT = {"width": 1280, "height": 900}
RUN_ALL_TIMEOUT_S = 240            # a cold numba cache compiles for ~45 s on two busy cores
LATENCY = {}                       # notebook -> ms from the input event to the new image, filled by the test

# Settings of the JupyterLab under test, in its own settings directory: nothing saved over the
# copies (no autosave), every cell in the DOM (no windowing), no request to the internet (news, updates).
SETTINGS = {
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false",
                                                                        "checkForUpdates": False},
}

# Lab extensions switched off in the server under test (none; the negative control of the MyST check
# sets ["jupyterlab-myst"] and sees the raw roles).
DISABLED_EXTENSIONS: list[str] = []

# One slider per chapter: notebook -> (explorer, slider description, values typed into its readout in turn).
MOVES = {
    "02_mpc.ipynb": ("mpc", "Q2", ("5", "1", "20")),
    "04_measures.ipynb": ("ctc", "kd1", ("0.5", "2", "0.2")),   # 0.5 and 0.2: ~100 % overshoot, new y-range
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _descendants(pid: int) -> list[int]:
    import psutil

    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _stop(pids: list[int]) -> None:
    """SIGTERM then SIGKILL each PID still alive (the server first, then its kernels)."""
    import psutil

    procs = []
    for pid in pids:
        try:
            p = psutil.Process(pid)
            p.terminate()
            procs.append(p)
        except psutil.NoSuchProcess:
            pass
    _, alive = psutil.wait_procs(procs, timeout=10)
    for p in alive:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(alive, timeout=5)


@pytest.fixture(scope="module")
def lab():
    """A JupyterLab server over a temporary copy of book/; yields its URL, token and root."""
    chromium = _chromium()
    jupyter = Path(sys.executable).with_name("jupyter")
    if not jupyter.is_file():
        pytest.fail("jupyter is not installed: pip install -r environment.txt", pytrace=False)
    hashes = {name: hashlib.sha256((ROOT / "book" / name).read_bytes()).hexdigest() for name in MOVES}
    with tempfile.TemporaryDirectory(prefix="tsompc-lab-") as tmp:
        tmp = Path(tmp)
        root = tmp / "book"
        shutil.copytree(ROOT / "book", root, ignore=shutil.ignore_patterns("_build", ".ipynb_checkpoints"))
        for name, value in SETTINGS.items():
            path = tmp / "settings" / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(value), encoding="utf-8")
        labconfig = tmp / "config" / "labconfig"
        labconfig.mkdir(parents=True)
        (labconfig / "page_config.json").write_text(
            json.dumps({"disabledExtensions": {name: True for name in DISABLED_EXTENSIONS}}), encoding="utf-8")
        token, port = secrets.token_hex(16), _free_port()
        env = dict(os.environ, JUPYTERLAB_SETTINGS_DIR=str(tmp / "settings"),
                   JUPYTERLAB_WORKSPACES_DIR=str(tmp / "workspaces"), JUPYTER_CONFIG_DIR=str(tmp / "config"),
                   JUPYTER_RUNTIME_DIR=str(tmp / "runtime"), PYTHONPATH=os.pathsep.join(
                       [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
                   OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        log = open(tmp / "server.log", "w+", encoding="utf-8")
        server = subprocess.Popen(
            [str(jupyter), "lab", "--no-browser", "--ip=127.0.0.1", f"--port={port}", "--port-retries=0",
             f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
             "--LabApp.expose_app_in_browser=True", "--LabApp.extension_manager=readonly",
             *(["--allow-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else [])],
            cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
        url = f"http://127.0.0.1:{port}/"
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    with urllib.request.urlopen(f"{url}api/status?token={token}", timeout=2) as r:
                        if r.status == 200:
                            break
                except OSError:
                    pass
                if server.poll() is not None or time.monotonic() > deadline:
                    log.seek(0)
                    pytest.fail(f"JupyterLab did not start (exit {server.poll()}):\n{log.read()[-3000:]}",
                                pytrace=False)
                time.sleep(0.3)
            yield {"url": url, "token": token, "root": root, "chromium": chromium, "pid": server.pid,
                   "hashes": hashes}
        finally:
            _stop([server.pid, *_descendants(server.pid)])      # the server, then the kernels it started
            log.close()


@pytest.fixture(scope="module")
def page(lab):
    """One headless Chromium page on the JupyterLab of :func:`lab`, with its JavaScript errors."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=lab["chromium"], args=FLAGS, headless=True)
        context = browser.new_context(viewport=VIEWPORT, service_workers="block")
        pg = context.new_page()
        pg.errors = []
        pg.on("pageerror", lambda e: pg.errors.append(f"JavaScript exception: {e}"))
        try:
            pg.goto(f"{lab['url']}lab?token={lab['token']}", wait_until="load", timeout=60_000)
            pg.wait_for_function("window.jupyterapp && window.jupyterapp.shell && "
                                 "document.querySelector('#jp-main-dock-panel')", timeout=60_000)
            yield pg
        finally:
            context.close()
            browser.close()


_OPEN = """async (path) => {
  const app = window.jupyterapp;
  const panel = await app.commands.execute('docmanager:open', {path, factory: 'Notebook'});
  await panel.context.ready;
  await panel.sessionContext.ready;
  while (!panel.sessionContext.session || !panel.sessionContext.session.kernel ||
         panel.sessionContext.session.kernel.status !== 'idle')
    await new Promise(r => setTimeout(r, 100));
  app.shell.activateById(panel.id);
  window._tsompcPanel = panel;
  return panel.content.model.cells.length;
}"""

_RUN_ALL = """async (timeout) => {
  const app = window.jupyterapp, panel = window._tsompcPanel, start = performance.now();
  await app.commands.execute('notebook:run-all-cells');
  const code = () => Array.from(panel.content.model.cells).filter(c => c.type === 'code');
  // done: every code cell has an execution count and the kernel is idle
  while (code().some(c => c.executionCount === null || c.executionCount === undefined) ||
         panel.sessionContext.session.kernel.status !== 'idle') {
    if (performance.now() - start > timeout) return ['Run All did not finish in ' + timeout / 1000 + ' s'];
    await new Promise(r => setTimeout(r, 200));
  }
  const problems = [];
  // a fresh kernel ran every code cell once, in order
  const counts = code().map(c => c.executionCount);
  if (counts.some((n, i) => n !== i + 1)) problems.push(`execution counts ${counts.join(',')}, expected 1..${counts.length}`);
  code().forEach((c, i) => {
    for (let k = 0; k < c.outputs.length; k++) {
      const o = c.outputs.get(k).toJSON();
      if (o.output_type === 'error') problems.push(`code cell ${i}: ${o.ename}: ${o.evalue}`);
      if (o.output_type === 'stream' && o.name === 'stderr') problems.push(`code cell ${i} stderr: ${o.text}`);
    }
  });
  return problems;
}"""

_MYST = r"""() => {
  const panel = window._tsompcPanel;
  const md = Array.from(panel.content.node.querySelectorAll('.jp-MarkdownCell .jp-RenderedMarkdown, .jp-MarkdownCell .myst'));
  const text = md.map(e => e.innerText).join('\n');
  const raw = [];
  // a role left as text ({cite}`key` shows as "{cite}key" once the backticks became code) or a (label)= target
  for (const m of text.matchAll(/\{(cite(:[pt])?|eq|numref|ref|doc|math|term|download)\}|^\([\w-]+\)=\s*$/gm))
    raw.push(m[0]);
  return {cells: md.length, myst: panel.content.node.querySelectorAll('.jp-MarkdownCell .myst').length,
          raw: raw.slice(0, 10),
          // jupyterlab-myst renders {cite} as the key marked "Citation Not Found": it reads no .bib file
          citations: panel.content.node.querySelectorAll('.jp-MarkdownCell .myst cite, .jp-MarkdownCell .myst [title^="Citation"]').length};
}"""

# The explorer's parts: the slider by its description, its readout, the image and the table after it.
_WIDGET = """(name) => {
  const panel = window._tsompcPanel;
  const sliders = Array.from(panel.content.node.querySelectorAll('.widget-slider'));
  const slider = sliders.find(s => s.querySelector('.widget-label').textContent.trim() === name);
  if (!slider) return null;
  const box = slider.closest('.jp-OutputArea-output');
  const img = box.querySelector('img');
  const tables = box.querySelectorAll('.widget-html-content');
  const readouts = Array.from(box.querySelectorAll('.widget-slider')).map(s =>
      [s.querySelector('.widget-label').textContent.trim(), s.querySelector('.widget-readout').textContent.trim()]);
  return {src: img.src, table: tables[tables.length - 1].innerHTML, readouts};
}"""

_MOVE = """async ([name, value]) => {
  const panel = window._tsompcPanel;
  const slider = Array.from(panel.content.node.querySelectorAll('.widget-slider'))
      .find(s => s.querySelector('.widget-label').textContent.trim() === name);
  const box = slider.closest('.jp-OutputArea-output');
  const img = box.querySelector('img');
  const readout = slider.querySelector('.widget-readout');
  const tables = box.querySelectorAll('.widget-html-content'), table = tables[tables.length - 1];
  const before = img.src, beforeTable = table.innerHTML;
  readout.focus();
  document.getSelection().selectAllChildren(readout);
  readout.textContent = value;
  const event = new KeyboardEvent('keydown', {key: 'Enter', keyCode: 13, which: 13, bubbles: true, cancelable: true});
  const start = performance.now();
  readout.dispatchEvent(event);
  readout.blur();
  // the new image decoded and the new table in the page (they come in two widget messages)
  let imageMs = null, tableMs = null;
  while (imageMs === null || tableMs === null) {
    if (performance.now() - start > 60000) return {timeout: true};
    await new Promise(r => requestAnimationFrame(r));
    if (imageMs === null && img.src !== before) { await img.decode(); imageMs = performance.now() - start; }
    if (tableMs === null && table.innerHTML !== beforeTable) tableMs = performance.now() - start;
  }
  const ms = Math.max(imageMs, tableMs);
  const blob = await (await fetch(img.src)).blob();
  const png = await new Promise(r => { const f = new FileReader(); f.onload = () => r(f.result); f.readAsDataURL(blob); });
  return {ms, png: png.split(',')[1]};
}"""


_WIDGET_READY = """(name) => {
  const slider = Array.from(window._tsompcPanel.content.node.querySelectorAll('.widget-slider'))
      .find(s => s.querySelector('.widget-label').textContent.trim() === name);
  return slider && slider.closest('.jp-OutputArea-output').querySelector('img[src^="blob:"]');
}"""


def _pixels(png: bytes):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _fresh_pixels(result, dpi: int = 80):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from tsompc.explore import draw_step

    fig = draw_step(result)
    fig.set_dpi(dpi)
    FigureCanvasAgg(fig).draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def _cell_text(html: str) -> list[str]:
    return [re.sub(r"<[^>]+>", "", c).strip() for c in re.findall(r"<t[dh][^>]*>.*?</t[dh]>", html, flags=re.S)]


@pytest.mark.parametrize("notebook", list(MOVES))
def test_chapter_runs_renders_myst_and_its_slider_redraws_the_truth(lab, page, notebook):
    from tsompc.explore import default_params, explore
    from tsompc.protocol import KIND_PARAMETERS as PARAMETERS

    kind, name, values = MOVES[notebook]
    page.errors.clear()
    assert page.evaluate(_OPEN, notebook) > 10
    t0 = time.monotonic()
    problems = page.evaluate(_RUN_ALL, RUN_ALL_TIMEOUT_S * 1000)
    run_all_s = time.monotonic() - t0
    assert not problems, f"{notebook}, Run All:\n" + "\n".join(problems)

    myst = page.evaluate(_MYST)
    assert myst["myst"] == myst["cells"] > 5, f"{notebook}: markdown cells not rendered by jupyterlab-myst: {myst}"
    assert not myst["raw"], f"{notebook}: MyST markup left raw in JupyterLab: {myst['raw']}"
    assert myst["citations"] > 0, f"{notebook}: no {{cite}} role rendered as a citation: {myst}"

    page.wait_for_function(_WIDGET_READY, arg=name, timeout=30_000)
    params = list(default_params(kind))           # the explorer starts at the chapter's default design
    before = page.evaluate(_WIDGET, name)
    latencies = []
    for typed in values:
        moved = page.evaluate(_MOVE, [name, typed])
        assert not moved.get("timeout"), f"{notebook}: no new image 60 s after typing {name} = {typed}"
        latencies.append(moved["ms"])
        after = page.evaluate(_WIDGET, name)
        assert after["src"] != before["src"] and after["table"] != before["table"], \
            f"{notebook}: {name} = {typed} changed no figure or table"
        assert float(dict(after["readouts"])[name]) == pytest.approx(float(typed)), after["readouts"]

        # the design shown: the default with the moved slider at the typed value; its metrics and figure
        params[PARAMETERS[kind].index(name)] = float(typed)
        result = explore(kind, tuple(params))
        expected = _cell_text(result.metrics.round(4).to_html())
        assert _cell_text(after["table"])[:len(expected)] == expected, f"{name} = {typed}: {after['table']}"
        shown, fresh = _pixels(base64.b64decode(moved["png"])), _fresh_pixels(result)
        assert shown.shape == fresh.shape
        off = np.abs(shown - fresh).max(axis=2) > 64
        assert off.mean() < 1e-3, f"{notebook}, {name} = {typed}: {off.mean():.2%} of the pixels differ " \
                                  "from a fresh draw_step of the design"
        before = after
    assert not page.errors, "\n".join(page.errors)
    LATENCY[notebook] = [round(ms) for ms in latencies]
    print(f"\nJUPYTERLAB_LATENCY {notebook}: Run All {run_all_s:.1f} s; {name} = {', '.join(values)}: "
          f"{LATENCY[notebook]} ms from the Enter key to the new image and table (median {statistics.median(latencies):.0f} ms)")
    page.evaluate("async () => { const p = window._tsompcPanel; await p.sessionContext.shutdown(); p.dispose(); }")


def test_committed_notebooks_untouched(lab):
    """The run above worked on copies: the chapters in book/ are byte for byte as before the server started."""
    assert {name: hashlib.sha256((ROOT / "book" / name).read_bytes()).hexdigest() for name in MOVES} == lab["hashes"]
