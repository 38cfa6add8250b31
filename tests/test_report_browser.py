"""The demo report renders in a real headless browser: every figure loads, no script error.

Drives Debian's chromium (``/usr/bin/chromium``, installed by ``.ci/run`` when missing)
through the Chrome DevTools Protocol over ``--remote-debugging-pipe`` (file descriptors 3
and 4, NUL-separated JSON messages), so no browser is downloaded and no Python package
beyond the standard library is needed.  In CI (``CI`` set) a missing chromium is a
failure, not a skip.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest

CANDIDATES = ("/usr/bin/chromium", "/usr/lib/chromium/chromium", "chromium",
              "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    for c in CANDIDATES:
        path = c if os.path.isabs(c) else shutil.which(c)
        if path and os.path.exists(path) and os.access(path, os.X_OK):
            return path
    return None


def _high_fd(fd: int) -> int:
    """A close-on-exec duplicate of ``fd`` numbered 10 or above (the original is closed)."""
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return new


class Browser:
    """A headless chromium driven over the DevTools pipe (one page)."""

    def __init__(self, executable: str, *, width: int = 1200, height: int = 900,
                 timeout: float = 60.0) -> None:
        self.timeout = timeout
        self.profile = tempfile.mkdtemp(prefix="aeroftc-chromium-")
        # keep the child's ends above fd 4, so the dup2 to 3 and 4 below never clobbers one
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        to_child_r, from_child_w = (_high_fd(fd) for fd in (to_child_r, from_child_w))

        def child_fds() -> None:  # chromium reads commands on fd 3, writes replies on fd 4
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        args = [executable, "--headless=new", "--remote-debugging-pipe", "--no-sandbox",
                "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run",
                "--no-default-browser-check", "--disable-extensions", "--mute-audio",
                f"--user-data-dir={self.profile}", f"--window-size={width},{height}"]
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, preexec_fn=child_fds,
                                     # fds are non-inheritable (PEP 446) except the
                                     # two dup2'ed above, so nothing else leaks
                                     close_fds=False)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict[str, Any]] = []
        self.session: str | None = None

    # -- protocol ------------------------------------------------------------------------
    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._from_child], [], [], left)
            if ready:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe "
                                       f"(exit code {self.proc.poll()})")
                self._buf += chunk
        raw, _, self._buf = self._buf.partition(b"\0")
        return json.loads(raw)

    def send(self, method: str, params: dict[str, Any] | None = None, *,
             session: bool = True) -> dict[str, Any]:
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, method: str) -> dict[str, Any]:
        for ev in self.events:
            if ev.get("method") == method:
                return ev
        deadline = time.monotonic() + self.timeout
        while True:
            ev = self._read_message(deadline)
            self.events.append(ev)
            if ev.get("method") == method:
                return ev

    # -- page ----------------------------------------------------------------------------
    def open(self, url: str, *, width: int = 1200, height: int = 900) -> None:
        target = self.send("Target.createTarget", {"url": "about:blank"}, session=False)
        att = self.send("Target.attachToTarget", {"targetId": target["targetId"],
                                                  "flatten": True}, session=False)
        self.session = att["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.send(f"{domain}.enable")
        self.send("Emulation.setDeviceMetricsOverride", {
            "width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        self.events.clear()
        self.send("Page.navigate", {"url": url})
        self.wait_event("Page.loadEventFired")

    def evaluate(self, expression: str) -> Any:
        res = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                             "awaitPromise": True})
        if "exceptionDetails" in res:
            raise RuntimeError(f"evaluate failed: {res['exceptionDetails']}")
        return res["result"].get("value")

    def screenshot(self, path: Path, *, width: int = 1200) -> Path:
        h = int(self.evaluate("document.documentElement.scrollHeight"))
        self.send("Emulation.setDeviceMetricsOverride", {
            "width": width, "height": min(h, 16000), "deviceScaleFactor": 1, "mobile": False})
        shot = self.send("Page.captureScreenshot", {"format": "png"})
        path.write_bytes(base64.b64decode(shot["data"]))
        return path

    def errors(self) -> list[str]:
        out = []
        for ev in self.events:
            m, p = ev.get("method"), ev.get("params", {})
            if m == "Runtime.exceptionThrown":
                out.append(f"exception: {p.get('exceptionDetails', {}).get('text')}")
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append(f"console.{p.get('type')}: {p.get('args')}")
            elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                out.append(f"log: {p['entry'].get('text')} {p['entry'].get('url', '')}")
        return out

    def close(self) -> None:
        try:
            self.send("Browser.close", session=False)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for fd in (self._to_child, self._from_child):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture(scope="module")
def chromium() -> str:
    exe = find_chromium()
    if exe is None:
        msg = ("chromium is not installed (apt-get install chromium); the browser test of the "
               "report needs it")
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return exe


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The report of ``aeroftc demo``, made once per session (shared with test_report.py)."""
    from test_report import shared_demo

    return shared_demo(tmp_path_factory)[0]


def test_report_renders_in_chromium(chromium: str, report_dir: Path, tmp_path: Path) -> None:
    meta = json.loads((report_dir / "report.json").read_text())
    n_figures = sum(len(s["figures"]) for s in meta["sections"].values())
    assert n_figures >= 1
    browser = Browser(chromium)
    try:
        browser.open((report_dir / "index.html").as_uri())
        state = browser.evaluate("""(() => {
            const imgs = [...document.images].map(i => ({ok: i.complete && i.naturalWidth > 0,
                w: i.naturalWidth, h: i.naturalHeight, alt: i.alt.slice(0, 60)}));
            const svgs = [...document.querySelectorAll('svg')].map(s => {
                const r = s.getBoundingClientRect(); return {ok: r.width > 0 && r.height > 0}; });
            return {imgs, svgs, title: document.title,
                    sections: document.querySelectorAll('section').length,
                    tables: document.querySelectorAll('section table').length,
                    glance: document.querySelectorAll('nav table tbody tr').length,
                    scripts: document.scripts.length,
                    remote: [...document.querySelectorAll('[src]')].map(e => e.src)
                              .filter(s => !s.startsWith('data:'))};
        })()""")
        shot = browser.screenshot(tmp_path / "screenshot.png")
        errors = browser.errors()
    finally:
        browser.close()
    assert errors == [], errors
    assert len(state["imgs"]) + len(state["svgs"]) == n_figures
    bad = [i for i in state["imgs"] + state["svgs"] if not i["ok"]]
    assert bad == [], bad
    assert all(i["w"] >= 300 and i["h"] >= 200 for i in state["imgs"]), state["imgs"]
    assert state["remote"] == []            # self-contained: nothing loaded from elsewhere
    assert state["scripts"] == 0
    assert state["sections"] == len(meta["sections"])
    assert state["tables"] == sum(t["show"] for s in meta["sections"].values()
                                  for t in s["tables"].values())
    assert state["glance"] == len(meta["sections"])   # the summary table at the top
    assert meta["title"] == state["title"]
    png = shot.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_broken_figure_is_detected(chromium: str, tmp_path: Path) -> None:
    """The check above can fail: a page with a corrupt image and a script error is caught."""
    page = tmp_path / "bad.html"
    page.write_text('<!DOCTYPE html><html><body><img src="data:image/png;base64,AAAA">'
                    "<script>undefined_function()</script></body></html>")
    browser = Browser(chromium)
    try:
        browser.open(page.as_uri())
        ok = browser.evaluate("[...document.images].map(i => i.naturalWidth > 0)")
        errors = browser.errors()
    finally:
        browser.close()
    assert ok == [False]
    assert any("undefined_function" in e or "exception" in e for e in errors), errors
