"""The built documentation site, opened in headless Chromium.

Runs when ``HOLDLIMIT_SITE`` names a built site (``.ci/run`` builds one with
a local MathJax, ``HOLDLIMIT_MATHJAX``, since CI has no network); skipped
otherwise. Each page is loaded in a real browser, inside an iframe of a check
page served from the same origin, which reports what the reader's browser
made of it: figures loaded with their pixel sizes, and every formula
typeset by MathJax without errors. Screenshots go to
``HOLDLIMIT_SCREENSHOTS`` (a temporary directory by default) for a person to
look at.
"""

from __future__ import annotations

import functools
import http.server
import json
import os
import pathlib
import re
import shutil
import subprocess
import tempfile
import threading

import matplotlib.image
import numpy as np
import pytest

SITE = os.environ.get("HOLDLIMIT_SITE")
pytestmark = pytest.mark.skipif(not SITE, reason="set HOLDLIMIT_SITE to a built docs site (.ci/run does)")

#: Pages and the least each must show: executed cell outputs and figures.
PAGES = {
    "index.html": (0, 0),
    "tutorials/certify.html": (10, 2),
    "tutorials/robustness.html": (8, 1),
    "tutorials/design.html": (5, 1),
    "tutorials/ring.html": (6, 2),
    "tutorials/open_road.html": (5, 2),
    "tutorials/timing.html": (6, 3),
    "tutorials/mixed.html": (8, 3),
    "tutorials/safety.html": (7, 2),
    "tutorials/as_they_are.html": (7, 2),
    "theory.html": (2, 0),
    "conventions.html": (5, 0),
    "api/generated/sampledata.lifted_hold_limit.html": (0, 0),
}

CHECK = """<!doctype html><html><body>
<iframe id="page" src="{page}" width="1280" height="2000"></iframe><pre id="out">pending</pre>
<script>
const frame = document.getElementById("page");
frame.onload = () => {{
  const report = () => {{
    const d = frame.contentDocument;
    const figures = [...d.images].filter(i => i.src.includes("/_images/"));
    const jax = frame.contentWindow.MathJax;
    document.getElementById("out").textContent = JSON.stringify({{
      figures: figures.map(i => [i.complete, i.naturalWidth, i.naturalHeight]),
      math: d.querySelectorAll(".math").length,
      typeset: d.querySelectorAll("mjx-container").length,
      errors: d.querySelectorAll("mjx-merror").length,
      mathjax: jax ? (jax.version || "loaded") : null,
    }});
  }};
  const jax = frame.contentWindow.MathJax;
  if (jax && jax.startup && jax.startup.promise) jax.startup.promise.then(() => setTimeout(report, 500));
  else setTimeout(report, 5000);
}};
</script></body></html>"""

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars"]


@pytest.fixture(scope="module")
def site():
    root = pathlib.Path(SITE).resolve()
    assert (root / "index.html").is_file(), f"HOLDLIMIT_SITE={root} holds no built site"
    return root


@pytest.fixture(scope="module")
def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    assert exe, "headless Chromium is needed (Debian package chromium)"
    return exe


@pytest.fixture(scope="module")
def server(site):
    class Handler(http.server.SimpleHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (http.server's name)
            match = re.fullmatch(r"/__check__/(.+)", self.path)
            if not match:
                return super().do_GET()
            body = CHECK.format(page="/" + match.group(1)).encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(site)))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()


@pytest.fixture(scope="module")
def shots():
    out = pathlib.Path(os.environ.get("HOLDLIMIT_SCREENSHOTS") or tempfile.mkdtemp(prefix="holdlimit-shots-"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def _browser(chromium, *args, timeout=120):
    with tempfile.TemporaryDirectory() as profile:
        run = subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args],
                             capture_output=True, text=True, timeout=timeout)
    return run.stdout


def test_the_site_loads_mathjax_from_itself(site):
    # A CDN script would not load here (no network) nor on an offline reader's machine.
    text = (site / "theory.html").read_text()
    assert re.search(r'<script[^>]+src="_static/mathjax/tex-mml-chtml\.js', text), \
        "build with HOLDLIMIT_MATHJAX set to MathJax 3's es5 folder for an offline check"


@pytest.mark.parametrize("page", PAGES)
def test_page_renders_in_a_browser(page, site, chromium, server, shots):
    outputs, figures = PAGES[page]
    html = (site / page).read_text()
    assert html.count('class="cell_output') >= outputs
    assert "Traceback (most recent call last)" not in html
    dom = _browser(chromium, "--virtual-time-budget=30000", "--dump-dom", f"{server}/__check__/{page}")
    match = re.search(r'<pre id="out">(.*?)</pre>', dom, flags=re.S)
    assert match and match.group(1) != "pending", f"the check page did not report on {page}"
    report = json.loads(match.group(1).replace("&quot;", '"'))
    assert len(report["figures"]) >= figures
    for complete, width, height in report["figures"]:
        assert complete and width > 100 and height > 100, f"a figure of {page} did not load: {report}"
    if report["math"]:
        assert report["mathjax"], f"MathJax did not load on {page}"
        assert report["typeset"] >= report["math"] and report["errors"] == 0, report
    shot = shots / (page.replace("/", "_").removesuffix(".html") + ".png")
    _browser(chromium, "--window-size=1280,1600", f"--screenshot={shot}", "--virtual-time-budget=30000",
             f"{server}/{page}")
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (1600, 1280) and float(np.std(pixels[..., :3])) > 0.02, "a blank screenshot"
