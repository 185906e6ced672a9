"""The console in a real browser: Debian's chromium driven by Playwright (end to end).

Skipped, with the reason, where Playwright or a chromium binary is missing; ``.ci/run``
installs Debian's ``chromium`` so CI runs them (``CAROTE_REQUIRE_BROWSER=1`` turns a skip into
a failure there). Playwright only drives the system browser (``executable_path``); it never
downloads one. Each test bounds its waits; none asserts a frame rate (software WebGL applies only
a few updates a second).
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.browser

pytest.importorskip("mujoco")
pytest.importorskip("viser")

CHROMIUM = next(
    (
        path
        for path in (
            os.environ.get("CAROTE_CHROMIUM", ""),
            shutil.which("chromium") or "",
            shutil.which("chromium-browser") or "",
        )
        if path
    ),
    "",
)
FLAGS = [
    "--no-sandbox",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
SCREENSHOTS = Path(__file__).resolve().parent.parent / "out" / "console"


def _skip_or_fail(reason: str) -> None:
    if os.environ.get("CAROTE_REQUIRE_BROWSER") == "1":
        pytest.fail(f"browser tests required (CAROTE_REQUIRE_BROWSER=1) but {reason}")
    pytest.skip(reason)


def _wait_for(condition: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _skip_or_fail("Playwright is not installed (pip install 'playwright>=1.66')")
    if not CHROMIUM:
        _skip_or_fail("no chromium binary found (apt-get install chromium, or set CAROTE_CHROMIUM)")
    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        yield launched
        launched.close()


@pytest.fixture(scope="module")
def session() -> Iterator[Any]:
    from carote.console.server import ConsoleSession
    from carote.experiments.orbit import builtin_scenario

    console = ConsoleSession(builtin_scenario("fig3.3"), port=0)
    console.start()
    yield console
    console.close()


def _open(browser: Any, session: Any, init_script: str = "") -> Any:
    session.loop.reset()
    opened = session.bridge.opened
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    if init_script:
        page.add_init_script(init_script)
    page.goto(session.url, timeout=30_000)
    page.wait_for_selector("canvas", timeout=30_000)
    page.wait_for_selector("text=STOP", timeout=30_000)
    # The page's input script (keys, gamepad, heartbeat) links to the bridge.
    assert _wait_for(lambda: session.bridge.opened > opened, 20.0), "no input link"
    return page


def _command(session: Any) -> Any:
    return session.loop.gate.decide(session.loop.clock(), 0.0).command


#: A synthetic gamepad (standard mapping): left stick pushed right, LB (the dead-man) held.
FAKE_GAMEPAD = """
(() => {
  const buttons = Array.from({length: 17}, (_, k) => ({pressed: k === 4, value: k === 4 ? 1 : 0}));
  const pad = {id: "carote synthetic gamepad", index: 0, connected: true, mapping: "standard",
               axes: [0.8, 0.0, 0.0, 0.0], buttons: buttons, timestamp: 0};
  Object.defineProperty(Navigator.prototype, "getGamepads", {value: () => [pad, null]});
})();
"""

#: Lets a test hide the page: ``window.__caroteHidden = true`` and a ``visibilitychange``.
HIDEABLE = """
Object.defineProperty(Document.prototype, "visibilityState", {
  get() { return window.__caroteHidden ? "hidden" : "visible"; },
});
"""


def _enable(page: Any, session: Any) -> None:
    label = page.locator("label", has_text="enable (dead-man)")
    target = label.get_attribute("for", timeout=30_000)
    page.locator(f"[id='{target}']").check(force=True, timeout=30_000)
    assert _wait_for(lambda: session.loop.gate.decide(session.loop.clock(), 0.0).moving, 5.0)


def _ee(session: Any) -> Any:
    from carote.kinematics import frame_pose

    return frame_pose(session.loop.robot, session.loop.snapshot.q, "ee")[:3, 3]


def test_page_loads_with_canvas_camera_image_and_a_screenshot(browser: Any, session: Any) -> None:
    page = _open(browser, session)
    assert page.locator("canvas").count() >= 1
    # The camera image arrives as a blob: URL once the first frame is rendered.
    page.wait_for_selector("img[src^='blob:']", timeout=30_000)
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    shot = SCREENSHOTS / "console.png"
    page.screenshot(path=str(shot))
    import cv2

    pixels = cv2.imread(str(shot))
    assert pixels is not None
    assert pixels.shape[:2] == (800, 1280)
    assert float(np.std(pixels)) > 10.0  # not blank: controls, the scene and the image
    page.close()


def test_keyboard_slider_moves_the_end_effector_and_stop_zeroes(browser: Any, session: Any) -> None:
    page = _open(browser, session)
    _enable(page, session)
    before_command = session.loop.gate.decide(session.loop.clock(), 0.0).command
    before = _ee(session)
    slider = page.locator("[role=slider]").first
    slider.focus()
    for _ in range(20):  # 20 steps of 0.5 deg
        page.keyboard.press("ArrowRight")
    changed = _wait_for(
        lambda: (
            session.loop.gate.decide(session.loop.clock(), 0.0).command.longitude_deg
            != before_command.longitude_deg
        ),
        2.0,
    )
    assert changed, "the longitude command did not change on the server"
    assert _wait_for(lambda: float(np.linalg.norm(_ee(session) - before)) > 5e-3, 2.0)
    page.get_by_role("button", name="STOP").click(force=True, timeout=10_000)
    assert _wait_for(lambda: session.loop.snapshot.decision.reason == "STOP", 2.0)
    assert not session.loop.snapshot.u.any()
    page.close()


def test_a_held_key_changes_the_command_at_a_rate_and_release_stops(
    browser: Any, session: Any
) -> None:
    page = _open(browser, session)
    _enable(page, session)
    before = _command(session).longitude_deg
    page.keyboard.down("KeyD")
    try:
        assert _wait_for(lambda: session.loop.gate.rates.longitude_deg_s > 0.0, 5.0)
        assert _wait_for(lambda: (_command(session).longitude_deg - before) % 360.0 > 1.0, 5.0)
    finally:
        page.keyboard.up("KeyD")
    assert _wait_for(lambda: session.loop.gate.rates.is_zero(), 5.0)
    held = _command(session)
    time.sleep(0.3)
    assert _command(session) == held  # released: the command stays
    page.close()


def test_a_synthetic_gamepad_drives_the_longitude_rate(browser: Any, session: Any) -> None:
    page = _open(browser, session, FAKE_GAMEPAD)
    _enable(page, session)
    assert _wait_for(lambda: session.loop.gate.rates.longitude_deg_s > 0.0, 5.0)
    latest = session.bridge.latest
    assert latest is not None
    assert latest.axes[0] == pytest.approx(0.8)
    settings = session.bridge.settings
    d = settings.dead_zone
    expected = (0.8 - d) / (1 - d) * settings.longitude_deg_s
    assert session.loop.gate.rates.longitude_deg_s == pytest.approx(expected)
    page.get_by_role("button", name="STOP").click(force=True, timeout=10_000)
    assert _wait_for(lambda: session.loop.snapshot.decision.reason == "STOP", 2.0)
    page.close()


def test_hiding_the_page_stops_the_robot(browser: Any, session: Any) -> None:
    page = _open(browser, session, HIDEABLE)
    _enable(page, session)
    page.evaluate(
        "window.__caroteHidden = true; document.dispatchEvent(new Event('visibilitychange'))"
    )
    assert _wait_for(lambda: session.loop.snapshot.decision.notice == "page hidden", 2.0)
    assert not session.loop.snapshot.decision.moving
    assert _wait_for(lambda: not session.page.enable.value, 2.0)  # unticked on the page
    page.close()


def test_closing_the_page_stops_the_robot_within_the_timeout(browser: Any, session: Any) -> None:
    page = _open(browser, session)
    _enable(page, session)
    assert session.loop.snapshot.decision.moving or _wait_for(
        lambda: session.loop.snapshot.decision.moving, 2.0
    )
    page.close()
    timeout = session.loop.gate.timeout_s
    assert _wait_for(lambda: not session.loop.snapshot.decision.moving, timeout + 1.0)
    assert not session.loop.snapshot.u.any()


def test_the_scenario_selector_loads_another_scenario_stopped(browser: Any, session: Any) -> None:
    page = _open(browser, session)
    first = session.loop
    try:
        selector = page.locator("input[value='fig3.3']:not([type=hidden])")
        option = page.get_by_role("option", name="fig3.5", exact=True)
        selector.click(force=True, timeout=30_000)
        if not _wait_for(option.is_visible, 5.0):  # a busy page may miss the click: the keys
            selector.focus()
            page.keyboard.press("ArrowDown")
        option.click(force=True, timeout=30_000)
        assert _wait_for(lambda: session.loop.scenario.name == "fig3.5", 60.0)
        assert session.loop is not first
        assert not session.loop.snapshot.decision.moving
        assert not session.page.enable.value
    finally:
        page.close()
        session.switch_scenario("fig3.3")  # the next tests expect the first scene
