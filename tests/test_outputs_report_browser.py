"""The HTML report in a real headless browser (Chromium, driven over the DevTools protocol on a pipe).

Skipped, with the reason shown, where Chromium is not installed (``apt-get install chromium``).
The browser runs with every background service off, a fresh profile, DNS and proxy pointed
nowhere, so a page that needed the network would fail; the tests also record every request. On a two-axis
program the scrubber moves the carriage in x and y.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.plan import plan_program
from cobotplan.program import load_program

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium); "
                                                         "the report's browser tests need it")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-default-apps", "--mute-audio", "--proxy-server=127.0.0.1:9",
         "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=1200,900"]
#: Schemes a self-contained page may load from.
LOCAL_SCHEMES = ("file:", "data:", "blob:", "about:")
TIMEOUT = 60.0


class Browser:
    """Chromium with the DevTools protocol on a pipe (fds 3 and 4): no port, no network."""

    def __init__(self, profile: Path):
        to_child, self._out = os.pipe()
        self._in, from_child = os.pipe()
        # keep our ends away from 3 and 4, where the child's ends go
        moved = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (to_child, from_child)]
        for fd in (to_child, from_child):
            os.close(fd)
        to_child, from_child = moved

        def wire():
            os.dup2(to_child, 3)
            os.dup2(from_child, 4)

        self.proc = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe",
                                      "about:blank"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, preexec_fn=wire, close_fds=False)
        os.close(to_child)
        os.close(from_child)
        self._buffer = b""
        self._next = 0
        self.events: list[dict] = []
        self.session = None

    def close(self) -> None:
        try:
            self.send("Browser.close", session=False)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._in, self._out):
            os.close(fd)

    def _read(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from Chromium")
            chunk = os.read(self._in, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed the pipe")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def send(self, method: str, session: bool = True, **params) -> dict:
        self._next += 1
        message = {"id": self._next, "method": method, "params": params}
        if session and self.session is not None:
            message["sessionId"] = self.session
        os.write(self._out, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + TIMEOUT
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self._next:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, method: str, timeout: float = TIMEOUT) -> dict:
        deadline = time.monotonic() + timeout
        for event in self.events:
            if event.get("method") == method:
                return event
        while True:
            event = self._read(deadline)
            self.events.append(event)
            if event.get("method") == method:
                return event

    def open(self, url: str) -> None:
        target = self.send("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable")
        self.events.clear()
        self.send("Page.navigate", url=url)
        self.wait_for("Page.loadEventFired")

    def evaluate(self, expression: str):
        result = self.send("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def settle(self, seconds: float = 0.5) -> None:
        """Let the page run (animation frames, timers) for a moment."""
        self.evaluate(f"new Promise(r => setTimeout(r, {int(seconds * 1000)}))")

    def requests(self) -> list[str]:
        return [e["params"]["request"]["url"] for e in self.events if e.get("method") == "Network.requestWillBeSent"]

    def errors(self) -> list[str]:
        out = []
        for e in self.events:
            method, p = e.get("method"), e.get("params", {})
            if method == "Runtime.exceptionThrown":
                out.append(json.dumps(p["exceptionDetails"])[:500])
            elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
                out.append(p["entry"].get("text", ""))
            elif method == "Network.loadingFailed":
                out.append(f"failed to load: {p.get('errorText')}")
        return out


@pytest.fixture(scope="module")
def paper_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "paper.html"
    result = CliRunner().invoke(app, ["report", str(ROOT / "programs" / "paper_ur10_line.yaml"), "-o", str(out)])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def crossing_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "crossing.html"
    result = CliRunner().invoke(app, ["report", str(ROOT / "programs" / "infeasible_crossing.yaml"), "-o", str(out)])
    assert result.exit_code == 1, result.output
    return out


@pytest.fixture
def browser(tmp_path):
    b = Browser(tmp_path / "profile")
    try:
        yield b
    finally:
        b.close()


REPLAY = "window.cobotplanReplays['cobotplan-replay']"


def _open(browser: Browser, page: Path) -> None:
    browser.open(page.as_uri())
    browser.settle(0.5)


def test_the_page_loads_from_file_without_network_or_console_errors(browser, paper_report):
    _open(browser, paper_report)
    assert browser.errors() == []
    urls = browser.requests()
    assert urls and urls[0] == paper_report.as_uri()
    assert [u for u in urls if not u.startswith(LOCAL_SCHEMES)] == []
    # the 3-D view rendered into a WebGL canvas
    assert browser.evaluate(f"{REPLAY}.viewer.renderer.getContext() !== null") is True
    assert browser.evaluate("document.querySelectorAll('img.figure').length") == 3
    assert browser.evaluate("[...document.images].every(i => i.complete && i.naturalWidth > 0)") is True


def test_the_scene_holds_the_robot(browser, paper_report):
    _open(browser, paper_report)
    links = browser.evaluate(f"{REPLAY}.config.links.map(p => p[p.length - 1])")
    assert links == ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
                     "wrist_3_link"]
    # every link node carries a mesh of its own (not only through the links below it)
    counts = browser.evaluate(f"""{REPLAY}.config.links.map(p => {{
        const node = {REPLAY}.find(p);
        return node.children.filter(c => c.children.some(o => o.isMesh)).map(
            c => c.children.find(o => o.isMesh).geometry.attributes.position.count);
    }})""")
    assert len(counts) == 6 and all(c and max(c) > 100 for c in counts), counts  # a mesh, not a marker
    base = browser.evaluate(f"{REPLAY}.find(['meshcat', 'cobotplan', 'cart', 'arm']).children.length")
    assert base >= len(links) // 6 + 1  # the base link's mesh and the shoulder


def _expected_cart(t: float) -> float:
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    plan = plan_program(load_program(ROOT / "programs" / "paper_ur10_line.yaml"))
    return float(np.interp(t, plan.trajectory.times, plan.trajectory.joints[:, 0]))


def test_the_scrubber_moves_the_cart(browser, paper_report):
    _open(browser, paper_report)
    cart = f"{REPLAY}.find({REPLAY}.config.cart)"
    start = browser.evaluate(f"{cart}.position.x")
    assert start == pytest.approx(0.5, abs=1e-6)  # the taught q0 of P1
    shoulder = browser.evaluate(f"{REPLAY}.find({REPLAY}.config.links[0]).quaternion.toArray()")
    for t in (150.0, 199.0):
        browser.evaluate(f"""(() => {{
            const s = document.querySelector('#cobotplan-replay input.cp-replay-time');
            s.value = {t}; s.dispatchEvent(new Event('input'));
        }})()""")
        browser.settle(0.1)
        x = browser.evaluate(f"{cart}.position.x")
        assert x == pytest.approx(_expected_cart(t), abs=2e-4)
        shown = browser.evaluate("document.querySelector('#cobotplan-replay output.cp-replay-now').value")
        assert shown == f"t = {t:.2f} s"
    assert x != pytest.approx(start, abs=1e-3)
    assert browser.evaluate(f"{REPLAY}.find({REPLAY}.config.links[0]).quaternion.toArray()") != shoulder


def test_play_advances_and_pause_holds(browser, paper_report):
    _open(browser, paper_report)
    browser.evaluate("document.querySelector('#cobotplan-replay button.cp-replay-play').click()")
    browser.settle(0.6)
    playing = browser.evaluate(f"{REPLAY}.time()")
    assert playing > 0.5  # 10x real time by default for a 200 s program
    browser.evaluate("document.querySelector('#cobotplan-replay button.cp-replay-pause').click()")
    held = browser.evaluate(f"{REPLAY}.time()")
    browser.settle(0.3)
    assert browser.evaluate(f"{REPLAY}.time()") == held


def test_an_infeasible_program_opens_at_its_failing_instant(browser, crossing_report):
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    plan = plan_program(load_program(ROOT / "programs" / "infeasible_crossing.yaml"))
    seg = next(s for s in plan.segments if not s.ok)
    _open(browser, crossing_report)
    assert browser.errors() == []
    # crossing: the whole segment is in the region; the report shows the cart linear in
    # time, and the failing instant is where that passes closest to joint 1's axis
    m = seg.motion
    cart = np.interp(m.times, [m.t0, m.t1], [m.q_start[0], m.q_end[0]])
    gap = np.hypot(m.positions[:, 0] - cart - plan.robot.axis_xy[0], m.positions[:, 1] - plan.robot.axis_xy[1])
    expected = m.times[int(np.argmin(gap))]
    assert browser.evaluate(f"{REPLAY}.time()") == pytest.approx(expected - plan.segments[0].motion.t0, abs=1e-9)
    shown = browser.evaluate("document.querySelector('#cobotplan-replay output.cp-replay-now').value")
    assert shown == f"t = {expected:.2f} s"
    assert "infeasible" in browser.evaluate("document.body.innerText")


# -- two cart axes (tests/data/two_axes/overtake_near.yaml) -------------------------------------------------------


DATA = ROOT / "tests" / "data" / "two_axes"


runner = CliRunner()


@pytest.fixture(scope="module")
def near():
    """The base overtakes the flange on the near side, then carries the arm on (two segments)."""
    plan = plan_program(load_program(DATA / "overtake_near.yaml"))
    assert plan.ok and plan.robot.axes == 2
    return plan


def test_the_two_axis_report_plays_in_a_browser_and_the_scrubber_moves_the_carriage_in_x_and_y(near, browser,
                                                                                               tmp_path):
    out = tmp_path / "near.html"
    assert runner.invoke(app, ["report", str(DATA / "overtake_near.yaml"), "-o", str(out)]).exit_code == 0
    browser.open(out.as_uri())
    browser.settle(0.5)
    assert browser.errors() == []
    assert browser.evaluate("document.querySelectorAll('img.figure').length") == 6
    assert browser.evaluate("[...document.images].every(i => i.complete && i.naturalWidth > 0)") is True
    replay = "window.cobotplanReplays['cobotplan-replay']"
    cart = f"{replay}.find({replay}.config.cart)"
    rail = f"{replay}.find(['meshcat', 'cobotplan', 'rail_y'])"
    traj = near.trajectory
    seen = {}
    for t in (0.0, 5.0, 14.0):
        browser.evaluate(f"""(() => {{
            const s = document.querySelector('#cobotplan-replay input.cp-replay-time');
            s.value = {t}; s.dispatchEvent(new Event('input'));
        }})()""")
        browser.settle(0.1)
        x, y = browser.evaluate(f"[{cart}.position.x, {cart}.position.y]")
        assert x == pytest.approx(np.interp(t, traj.times, traj.joints[:, 0]), abs=2e-4)
        assert y == pytest.approx(np.interp(t, traj.times, traj.joints[:, 1]), abs=2e-4)
        assert browser.evaluate(f"{rail}.position.x") == pytest.approx(x, abs=1e-6)  # the y rail rides along x
        seen[t] = (x, y)
    assert seen[5.0][1] < -0.15 and seen[14.0][0] > seen[5.0][0] > seen[0.0][0]  # sideways round P, then on along x
