"""The explorer: its evaluations against the library, and the page in headless Chromium."""

from __future__ import annotations

import os
import shutil
import socket
import time

import numpy as np
import pytest

from dualarm_alloc import DualArm, Limits, allocate
from dualarm_alloc.exceptions import InputError
from dualarm_alloc.explore import Explorer, Settings
from dualarm_alloc.scenario.drag import Drag

Q = np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9])
F_E = np.array([10.0, 50.0, 0.0])


def _expected(speed: float, direction: float, tau_max: float) -> np.ndarray:
    """The paper robot's qp torques at the worked example, computed here from the library."""
    robot = DualArm.paper()
    kin = robot.kinematics(Q)
    w_d = Drag().wrench_at_b(robot.vehicle, kin.x_b, speed, np.radians(direction))
    return allocate(robot, Q, F_E, w_d, "qp", limits=Limits(tau_max)).tau


def test_explorer_evaluates_as_the_library() -> None:
    ex = Explorer("paper")
    st = ex.evaluate(Settings(speed=1.2, direction=30.0, tau_max=40.0, method="qp"))
    np.testing.assert_allclose(st.tau, _expected(1.2, 30.0, 40.0), atol=1e-12)
    assert np.all(np.abs(st.tau) <= 40.0 * (1 + 1e-9))


def test_explorer_offset_closes_both_hands() -> None:
    """The vehicle moved 3 cm along x: E and the clamp where they were, B 3 cm on."""
    ex = Explorer("paper")
    q = ex.configuration(0.03)
    kin, kin0 = DualArm.paper().kinematics(q), DualArm.paper().kinematics(Q)
    np.testing.assert_allclose(kin.x_e, kin0.x_e, atol=1e-9)
    np.testing.assert_allclose(kin.x_b - kin0.x_b, [0.03, 0.0, 0.0], atol=1e-9)
    with pytest.raises(InputError, match="method"):
        ex.evaluate(Settings(method="magic"))


#: Installed in the page before the key press: the time the page received the press
#: (the event's own stamp), and of the first change of the table's torques.
WATCH = """() => {
  const cell = () => document.querySelector("table tbody")?.innerText;
  const before = cell();
  window.__changed = null;
  const obs = new MutationObserver(() => {
    if (window.__changed === null && cell() !== before) {
      window.__changed = performance.now();
      obs.disconnect();
    }
  });
  obs.observe(document.body, {subtree: true, childList: true, characterData: true});
  window.__pressed = null;
  document.addEventListener("keydown", (e) => { window.__pressed = e.timeStamp; },
                            {capture: true, once: true});
}"""


def _chromium() -> str | None:
    for name in (os.environ.get("DUALARM_CHROMIUM"), "chromium", "chromium-browser"):
        if name and (path := shutil.which(name)):
            return path
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.browser
def test_the_page_updates_when_a_slider_moves(tmp_path, record_property) -> None:
    """Headless Chromium opens the page, sets the current's speed, reads the torques shown."""
    pytest.importorskip("viser")
    sync = pytest.importorskip("playwright.sync_api")
    chromium = _chromium()
    if chromium is None:
        pytest.skip("no Chromium installed (Debian: apt-get install chromium)")
    from dualarm_alloc.explore import serve

    port = _free_port()
    server = serve("paper", host="127.0.0.1", port=port, block=False)
    try:
        with sync.sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=chromium,
                args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
            )
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.goto(f"http://127.0.0.1:{port}")
            page.get_by_text("tau / limit", exact=True).wait_for(timeout=60_000)

            def shown() -> np.ndarray:
                cells = page.locator("table tr").all_inner_texts()
                rows = [c.split("\t") for c in cells if c.startswith("q")]
                return np.array([float(r[1]) for r in rows])

            before = shown()
            np.testing.assert_allclose(before, _expected(0.5, 0.0, 60.0), atol=6e-4)
            # The current's speed slider (the first), moved by the keyboard: to its start
            # and back to its end, twice. The page's own clock times each move, from the
            # key press to the first change of the table's torques (a MutationObserver in
            # the page). The page is left a second to settle first, as a user's page is:
            # right after it loads, the browser is still building the scene in software.
            thumb = page.get_by_role("slider").first
            want = _expected(2.0, 0.0, 60.0)
            latencies = []
            for key in ("End", "Home", "End"):
                page.wait_for_timeout(1000)
                thumb.focus()
                page.evaluate(WATCH)
                thumb.press(key)
                page.wait_for_function("window.__changed !== null", timeout=30_000)
                latencies.append(page.evaluate("window.__changed - window.__pressed"))
            latency = float(np.median(latencies))
            record_property("slider_to_torques_ms", latency)
            print(f"the page showed new torques {latency:.0f} ms after the slider moved "
                  f"(median of {', '.join(f'{v:.0f}' for v in latencies)} ms)")  # fmt: skip
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < 30:  # the last of the updates the key sent
                now = shown()
                if len(now) == len(want) and np.allclose(now, want, atol=6e-4):
                    break
                page.wait_for_timeout(20)
            np.testing.assert_allclose(shown(), want, atol=6e-4)
            assert np.abs(want - before).max() > 0.1  # the slider changed the answer
            page.screenshot(path=str(tmp_path / "explore.png"))
            assert (tmp_path / "explore.png").stat().st_size > 10_000
            browser.close()
    finally:
        server.stop()


def test_uvms_explorer_holds_both_hands() -> None:
    pytest.importorskip("pinocchio")
    from dualarm_alloc.spatial import uvms

    ex = Explorer("uvms")
    q = ex.configuration(0.1)
    kin, kin0 = ex.robot.kinematics(q), ex.robot.kinematics(np.asarray(uvms.HOME))
    np.testing.assert_allclose(kin.x_e, kin0.x_e, atol=1e-9)
    np.testing.assert_allclose(kin.p_b - kin0.p_b, [0.1, 0.0, 0.0], atol=1e-9)
    st = ex.evaluate(Settings(method="exact", offset=0.1, speed=1.0))
    np.testing.assert_allclose(st.w_e, st.f_e, atol=1e-6)  # exact delivers f_e (the audit)
    np.testing.assert_allclose(st.s, 0.0, atol=1e-6)  # and balances the vehicle
