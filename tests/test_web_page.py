"""The live page in a real headless browser (Debian's chromium driven by Playwright; no browser download),
against a real `teriyaki serve` on localhost: the page loads, a plan streams, execution advances, a
scripted joint drag makes SPEM replan and the page shows it, a new goal is reached, a screenshot shows
the object; and the same page on blocksworld as a list of atoms."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

httpx = pytest.importorskip("httpx")
playwright = pytest.importorskip("playwright.sync_api", reason="the ui-test extra (playwright) is not installed")
from conftest import start_server  # noqa: E402

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium installed (Debian: apt-get install chromium)")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def server():
    proc, url = start_server()
    yield url
    proc.terminate()
    proc.wait(timeout=30)


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def link_pixels(png: Path) -> int:
    """Pixels of the links' colour (#37474f) in a screenshot."""
    from matplotlib.image import imread

    img = imread(str(png))[..., :3]
    target = [0x37 / 255, 0x47 / 255, 0x4F / 255]
    return int((abs(img - target).max(axis=-1) < 0.02).sum())


def test_joint_bar_page_streams_executes_replans_after_a_drag(server: str, browser, tmp_path: Path) -> None:
    page = browser.new_page(viewport={"width": 1300, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server + "/ui/?speed=1&seed=5")
    page.wait_for_selector("#plan li[data-action]", timeout=30_000)  # the plan streams in
    page.wait_for_function("document.getElementById('executing').textContent !== '-'", timeout=30_000)
    assert page.locator("svg#world line.link").count() == 4 and page.locator("circle.joint").count() == 3
    shot = tmp_path / "joint_bar.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10_000 and link_pixels(shot) > 2_000  # the bar is drawn

    # a person turns joint1 by hand: drag its handle a quarter turn
    box = None
    for _ in range(100):  # the drawing is redrawn at every state change: catch the handle between two
        box = page.locator("circle[data-joint=joint1]").bounding_box()
        if box:
            break
        page.wait_for_timeout(20)
    assert box is not None  # joint1 sits at the end of the fixed first link: it never moves
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    before = page.evaluate("state.angles.joint1")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y - 120, steps=8)
    page.mouse.up()
    page.wait_for_function(f"state.angles.joint1 !== {before}", timeout=10_000)
    assert page.evaluate("state.disturbances") >= 1
    # SPEM notices (a failed precondition, or a plan used up short of the goal) and replans; the page shows it
    page.wait_for_function("parseInt(document.getElementById('counter-replans').textContent) >= 1", timeout=60_000)
    assert page.locator("#checks li", has_text="replan:").count() >= 1
    assert page.locator("#plan li.plan-break", has_text="replan").count() >= 1

    # a new goal: it is reached, and the drawing shows the goal's angles
    for joint, angle in (("joint1", "315"), ("joint2", "300"), ("joint3", "330")):
        page.select_option(f"#goal-{joint}", angle)
    page.click("#set-goal")
    page.wait_for_function("state.goal_angles.joint1 === 315 && state.angles.joint1 === 315 && "
                           "state.angles.joint2 === 300 && state.angles.joint3 === 330", timeout=90_000)
    assert page.evaluate("state.inapplicable_dispatched") == 0
    with page.expect_download() as download:
        page.click("#download")
    log = Path(download.value.path()).read_text()
    assert '"type": "check"' in log and '"type": "produced"' in log
    assert not errors, errors
    page.close()
    deadline = time.time() + 20  # the page's session is closed with it
    while httpx.get(server + "/healthz", timeout=5).json()["live_sessions"] != 0:
        assert time.time() < deadline, "the session outlived its page"
        time.sleep(0.2)


def test_blocksworld_page_shows_atoms(server: str, browser) -> None:
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    page.goto(server + "/ui/?domain=blocksworld&speed=4&seed=2")
    page.wait_for_selector("#atoms li", timeout=30_000)
    assert page.locator("#world").is_hidden() and page.locator("#atoms li").count() >= 5
    page.wait_for_function("episodes >= 1", timeout=60_000)
    assert page.locator("#checks li", has_text="goal reached").count() >= 1
    assert page.locator("#plan li[data-action]").count() >= 1
    page.close()


LIGHTS = """(define (domain lights) (:requirements :strips :typing :negative-preconditions) (:types light)
 (:predicates (on ?l - light))
 (:action switch-on :parameters (?l - light) :precondition (not (on ?l)) :effect (on ?l))
 (:action switch-off :parameters (?l - light) :precondition (on ?l) :effect (not (on ?l))))"""
ALL_OFF = """(define (problem off) (:domain lights) (:objects l1 l2 l3 - light)
 (:init (on l1) (on l2) (on l3)) (:goal (and (not (on l1)) (not (on l2)) (not (on l3)))))"""


@pytest.fixture(scope="module")
def model_server(tmp_path_factory: pytest.TempPathFactory):
    """A pipeline's model folder (a domain no built-in knows, a goal of negated atoms), served by name."""
    import subprocess
    import sys

    tmp = tmp_path_factory.mktemp("page-model")
    (tmp / "lights.pddl").write_text(LIGHTS)
    (tmp / "off.pddl").write_text(ALL_OFF)
    r = subprocess.run([sys.executable, "-m", "teriyaki.cli", "pipeline", str(tmp / "lights.pddl"),
                        str(tmp / "off.pddl"), "--out", str(tmp / "run"), "--tasks", "30", "--held-out", "4",
                        "--time-budget", "60", "--epochs", "4", "--hidden", "16", "--iterations", "2",
                        "--eval-time", "5", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    proc, url = start_server("--model", f"lights={tmp / 'run' / 'model'}")
    yield url, tmp
    proc.terminate()
    proc.wait(timeout=30)


def test_a_served_pipeline_model_has_its_own_live_page(model_server, browser) -> None:
    """Issue 43: any served model can be watched and disturbed: its test tasks, the state as atoms with the goal's
    literals still missing (negated ones too), SPEM on the domain's own disturbances, a pasted problem."""
    url, _ = model_server
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url + "/ui/?domain=lights&speed=2&seed=3")
    page.wait_for_selector("#atoms li", timeout=30_000)
    assert page.locator("#world").is_hidden() and page.locator("#problem").is_visible()
    assert "lights" in page.locator("#domain option").all_inner_texts()  # beside the built-ins
    tasks = page.locator("#task option").all_inner_texts()
    assert len(tasks) == 4  # the model folder's held-out tasks
    page.wait_for_function("episodes >= 1", timeout=60_000)
    assert page.locator("#checks li", has_text="goal reached").count() >= 1

    # a pasted problem: three lights on, all to be switched off; the page lists what is still missing
    page.evaluate("document.querySelector('#problem details').open = true")
    page.fill("#problem-text", ALL_OFF)
    page.click("#load-problem")
    page.wait_for_function("state && state.goal.includes('(not (on l1))')", timeout=30_000)
    page.wait_for_function("episodes >= 2", timeout=60_000)
    assert page.evaluate("state.missing.length") == 0
    # a random disturbance (someone switches a light) makes SPEM act again
    page.click("#disturb")
    page.wait_for_function("episodes >= 3", timeout=60_000)
    assert page.evaluate("state.inapplicable_dispatched") == 0 and page.evaluate("state.disturbances") >= 1
    assert not errors, errors
    page.close()
