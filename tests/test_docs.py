"""The documentation: the site's sources and files a user meets first, and the built site opened in
a real browser (headless Chromium over the DevTools protocol)."""

from __future__ import annotations

import contextlib
import functools
import http.server
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
BUILD = [sys.executable, "-m", "mkdocs", "build", "--strict"]  # the documented command


def _nav_files(nav) -> list[str]:
    out = []
    for entry in nav:
        value = next(iter(entry.values())) if isinstance(entry, dict) else entry
        out += _nav_files(value) if isinstance(value, list) else [value]
    return out


def test_every_page_of_the_navigation_has_its_source() -> None:
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    generated = {"reference/scenario-keys.md", "changelog.md", "generated/gallery"}
    pages = _nav_files(config["nav"])
    assert {"how-to/cpp-loop.md", "how-to/ros2-control.md"} <= set(pages)
    for page in pages:
        assert page in generated or (DOCS / page).is_file(), page
    assert config["strict"] is True


def test_the_readme_is_short_and_its_links_lead_somewhere() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [link for link in links if not re.match(r"https?://", link)]
    assert any(link.startswith("docs/") for link in local)
    for link in local:
        assert (ROOT / link).exists(), link
    assert "docs/assets/hero.png" in local


def test_citation_names_the_software_and_the_paper() -> None:
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["title"].startswith("elregion") and cff["authors"]
    (paper,) = cff["references"]
    assert paper["title"] == ("Adaptive Fuzzy-Region-Based Control of Euler–Lagrange Systems "
                              "With Kinematically Singular Configurations")
    assert paper["authors"][0]["family-names"] == "Yang"


def test_the_package_says_it_is_typed() -> None:
    assert (ROOT / "elregion" / "py.typed").is_file()
    config = (ROOT / "pyproject.toml").read_text()
    assert 'wheel.packages = ["elregion"]' in config  # the whole folder, py.typed with it


def test_the_changelog_has_this_round_and_0_1_0() -> None:
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert re.search(r"^## Unreleased$", text, re.M) and re.search(r"^## 0\.1\.0$", text, re.M)
    # The site shows it as a page of its own: its links would not resolve there.
    assert not re.search(r"\]\((?!https?://)", text)


# ----------------------------------------------------------------------------- the built site
class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


@contextlib.contextmanager
def serve(folder: Path):
    """The folder over HTTP on 127.0.0.1 (an ephemeral port) while the block runs."""
    handler = functools.partial(_Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)


class Browser:
    """Headless Chromium driven over ``--remote-debugging-pipe`` (no library, no port)."""

    def __init__(self, profile: Path) -> None:
        to_browser, self._in = os.pipe()
        self._out, from_browser = os.pipe()
        args = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                "--disable-background-networking", "--no-first-run",
                "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
                "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",  # nothing else
                "--window-size=1280,900",
                "--remote-debugging-pipe", "about:blank"]
        # Chromium reads the protocol on fd 3 and writes it on fd 4.
        self.proc = subprocess.Popen(
            ["bash", "-c", 'exec "$0" "$@" 3<&0 4>&1 </dev/null >/dev/null', *args],
            stdin=to_browser, stdout=from_browser, stderr=subprocess.DEVNULL,
            start_new_session=True)
        os.close(to_browser)
        os.close(from_browser)
        self._buf, self._id = b"", 0
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target,
                                 flatten=True)["sessionId"]

    def call(self, method: str, session: str | None = None, **params):
        self._id += 1
        message = {"id": self._id, "method": method, "params": params}
        if session:
            message["sessionId"] = session
        os.write(self._in, json.dumps(message).encode() + b"\0")
        while True:
            while b"\0" in self._buf:
                raw, self._buf = self._buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._id:
                    assert "error" not in reply, reply["error"]
                    return reply["result"]
            chunk = os.read(self._out, 1 << 16)
            assert chunk, "chromium closed the protocol pipe"
            self._buf += chunk

    def open(self, url: str) -> None:
        self.call("Page.navigate", self.session, url=url)

    def wait_for(self, expression: str, timeout: float = 60.0):
        """The value of a JavaScript expression once it is truthy (polled)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.call("Runtime.evaluate", self.session, expression=expression,
                              returnByValue=True)["result"].get("value")
            if value:
                return value
            time.sleep(0.25)
        pytest.fail(f"not within {timeout:g} s: {expression}")

    def close(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # this browser's processes only
        self.proc.wait(10)
        os.close(self._in)
        os.close(self._out)


# A page of the site's own origin that opens the others in a frame and reports what it saw.
PROBE = """<!doctype html><html><body><pre id="out">running</pre>
<iframe id="f" style="width:1200px;height:900px"></iframe><script>
const pages = PAGES, out = {pages: {}}, f = document.getElementById("f");
const wait = ms => new Promise(r => setTimeout(r, ms));
const load = url => new Promise(r => { f.onload = r; f.src = url; });
async function run() {
  for (const p of pages) {
    await load(p);
    const d = f.contentDocument, imgs = Array.from(d.querySelectorAll("article img"));
    for (let i = 0; i < 100 && imgs.some(im => !im.complete); i++) await wait(100);
    out.pages[p] = {h1: (d.querySelector("article h1") || {textContent: ""}).textContent,
      images: imgs.length, broken: imgs.filter(im => !(im.complete && im.naturalWidth > 0))
        .map(im => im.src), api: d.querySelectorAll("article .doc-object").length,
      text: d.querySelector("article").innerText.length};
  }
  await load("index.html");
  const d = f.contentDocument, input = d.querySelector("input.md-search__input");
  input.focus();
  input.value = "boundary_layer";
  input.dispatchEvent(new Event("input", {bubbles: true}));
  input.dispatchEvent(new KeyboardEvent("keyup", {bubbles: true, key: "r"}));
  for (let i = 0; i < 300; i++) {
    await wait(100);
    out.search = Array.from(d.querySelectorAll(".md-search-result__item a"))
      .map(a => a.getAttribute("href"));
    if (out.search.length) break;
  }
  out.meta = (d.querySelector(".md-search-result__meta") || {textContent: ""}).textContent.trim();
  document.getElementById("out").textContent = "DONE" + JSON.stringify(out);
}
run().catch(e => { document.getElementById("out").textContent = "ERROR " + e; });
</script></body></html>"""

PAGES = {
    "index.html": "elregion",
    "reference/api/robot/index.html": "Robot and singular sets",
    "reference/scenario-keys/index.html": "Scenario keys",
    "generated/gallery/own_loop/index.html": "Your own loop with step, hardware style",
}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    pytest.importorskip("mkdocs_gallery")
    pytest.importorskip("mkdocstrings_handlers.python")
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", MPLBACKEND="Agg",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    started = time.monotonic()
    proc = subprocess.run([*BUILD, "--site-dir", str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    print(f"mkdocs build --strict: {time.monotonic() - started:.1f} s")
    return out


@pytest.mark.slow
def test_the_built_key_page_lists_every_key(site) -> None:
    from elregion.scenario.config import leaf_fields

    html = (site / "reference" / "scenario-keys" / "index.html").read_text(encoding="utf-8")
    missing = [key for key in leaf_fields() if f"<code>{key}</code>" not in html]
    assert not missing


@pytest.mark.slow
def test_the_gallery_renders_every_example_with_its_figures(site) -> None:
    gallery = site / "generated" / "gallery"
    for name in ("own_urdf", "robot_by_name", "task_circle", "own_loop", "own_controller",
                 "mujoco_plant", "sweep"):
        html = (gallery / name / "index.html").read_text(encoding="utf-8")
        images = re.findall(r'<img[^>]+src="([^"]+mkd_glr_[^"]+\.png)"', html)
        assert images, name
        for src in images:
            assert (gallery / name / src).resolve().is_file(), (name, src)


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="needs headless Chromium: `chromium` is not on PATH")
def test_the_site_renders_in_a_browser_and_its_search_finds_a_key(site) -> None:
    (site / "_probe.html").write_text(PROBE.replace("PAGES", json.dumps(list(PAGES))))
    with tempfile.TemporaryDirectory() as profile, serve(site) as base:
        browser = Browser(Path(profile))
        try:
            browser.open(f"{base}/_probe.html")
            report = browser.wait_for(
                "(t => t.startsWith('DONE') || t.startsWith('ERROR') ? t : '')"
                "(document.getElementById('out').textContent)", timeout=90)
        finally:
            browser.close()
    assert report.startswith("DONE"), report
    seen = json.loads(report[4:])
    for page, title in PAGES.items():
        got = seen["pages"][page]
        assert got["h1"].rstrip("¶") == title, (page, got)
        assert got["broken"] == [], (page, got["broken"])
        assert got["text"] > 500, page
    assert seen["pages"]["index.html"]["images"] >= 1  # the picture
    assert seen["pages"]["generated/gallery/own_loop/index.html"]["images"] >= 1  # its figure
    assert seen["pages"]["reference/api/robot/index.html"]["api"] >= 5  # rendered docstrings
    assert re.match(r"[1-9]\d* matching documents?", seen["meta"]), seen["meta"]
    hits = [href.split("?")[0] for href in seen["search"]]
    assert any(h.endswith("reference/scenario-keys/") for h in hits), seen["search"]
    assert any(h.endswith("concepts/law/") for h in hits), seen["search"]
