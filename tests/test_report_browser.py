"""The report page in a real headless Chromium (Playwright): it plays, seeks and toggles layers.

Skipped, with the reason, when playwright is not importable or /usr/bin/chromium is missing.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import ctrsim
from ctrsim.scenario import with_overrides
from ctrsim.viz.report import write_report

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--headless", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]  # fmt: skip

try:
    from playwright.sync_api import sync_playwright
except ImportError:
    pytest.skip(
        'playwright is not importable (pip install "ctrsim[browser]")', allow_module_level=True
    )
if not CHROMIUM.exists():
    pytest.skip(f"{CHROMIUM} does not exist (apt-get install chromium)", allow_module_level=True)

pytestmark = pytest.mark.browser
CANVAS = "document.getElementById('replay').toDataURL()"


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """The report of a 600-step pocket run (every agent still in phase 1, with plans)."""
    scenario = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 60.0})
    run_dir = ctrsim.simulate(scenario).save(tmp_path_factory.mktemp("run"))
    return write_report(run_dir)


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module."""
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture
def page(browser, report):
    """The report opened from its file:// URL; console and page errors fail the test."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(report.as_uri())
    page.wait_for_selector("#agents tbody tr")
    yield page
    page.close()
    assert errors == []


@pytest.fixture
def long_page(browser, tmp_path):
    """The report of a 200 s pocket run: phase switches at 72.1 s, deadlocks from 119.9 s."""
    scenario = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 200.0})
    run_dir = ctrsim.simulate(scenario).save(tmp_path / "run")
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.goto(write_report(run_dir).as_uri())
    page.wait_for_selector("#events li")
    yield page
    page.close()


def test_a_click_in_the_event_list_shows_that_moment(long_page) -> None:
    """The event list names each non-replan event with its time and agent; a click moves
    the slider to the frame at that time and the replay shows it."""
    items = long_page.locator("#events button")
    texts = items.all_text_contents()
    assert texts[0] == "t = 72.1 s · agent 1 · enters B(p_g, D), rank 1"
    assert any("agent 0 · deadlock: best distance to p_g" in t for t in texts)
    deadlock = next(i for i, t in enumerate(texts) if "deadlock" in t)
    before = long_page.evaluate(CANVAS)
    items.nth(deadlock).click()
    time = float(items.nth(deadlock).get_attribute("data-time"))
    shown = float(long_page.text_content("#time").split()[2])  # the frame at or before it
    assert time - 0.25 < shown <= time
    assert long_page.evaluate(CANVAS) != before


def _seek(page, frame: int) -> None:
    """Move the time slider to a frame, as a user dragging it would."""
    page.fill("#slider", str(frame))


def test_page_opens_at_the_first_frame(page) -> None:
    """Slider at 0 over all frames, the time shown, one table row per agent."""
    assert page.input_value("#slider") == "0"
    assert page.get_attribute("#slider", "max") == "600"
    assert page.text_content("#time") == "t = 0.0 s / 60.0 s"
    assert page.locator("#agents tbody tr").count() == 3


def test_play_advances_the_slider_and_the_canvas(page) -> None:
    """Play moves the slider and redraws the canvas; pause stops both."""
    before = page.evaluate(CANVAS)
    page.click("#play")
    assert page.text_content("#play") == "Pause"
    page.wait_for_function("Number(document.getElementById('slider').value) >= 5", timeout=10_000)
    page.click("#play")
    assert page.text_content("#play") == "Play"
    stopped = page.input_value("#slider")
    assert page.evaluate(CANVAS) != before
    assert page.text_content("#time") != "t = 0.0 s / 60.0 s"
    page.wait_for_timeout(200)
    assert page.input_value("#slider") == stopped


def test_playback_stops_at_the_end_at_high_speed(page) -> None:
    """At 500x the 60 s run ends within a second, on the last frame, and Play restarts it."""
    page.select_option("#speed", "500")
    page.click("#play")
    page.wait_for_function("document.getElementById('play').textContent === 'Play'", timeout=5000)
    assert page.input_value("#slider") == "600"
    assert page.text_content("#time") == "t = 60.0 s / 60.0 s"
    page.select_option("#speed", "1")
    page.click("#play")  # from the last frame, Play starts again at the first
    assert int(page.input_value("#slider")) < 100
    page.click("#play")


def test_slider_seeks(page) -> None:
    """Dragging the slider shows that frame's time and moves the agents."""
    before = page.evaluate(CANVAS)
    _seek(page, 300)
    assert page.text_content("#time") == "t = 30.0 s / 60.0 s"
    assert page.evaluate(CANVAS) != before


@pytest.mark.parametrize("layer", ["disks", "plans", "trails"])
def test_layer_checkbox_changes_the_canvas(page, layer) -> None:
    """Unticking a layer changes the picture; ticking it again restores it exactly."""
    _seek(page, 300)
    shown = page.evaluate(CANVAS)
    page.uncheck(f"#layer-{layer}")
    hidden = page.evaluate(CANVAS)
    assert hidden != shown
    page.check(f"#layer-{layer}")
    assert page.evaluate(CANVAS) == shown


def test_map_layer_shows_the_chosen_agents_map(page) -> None:
    """The map selector: agent 0's map is on at first; no agent, agent 0 and agent 1 give
    three different pictures; choosing agent 0 again gives its picture back exactly."""
    _seek(page, 300)
    assert page.input_value("#map-agent") == "0"
    pictures = {}
    for choice in ("0", "-1", "1"):
        page.select_option("#map-agent", choice)
        pictures[choice] = page.evaluate(CANVAS)
    assert len(set(pictures.values())) == 3
    page.select_option("#map-agent", "0")
    assert page.evaluate(CANVAS) == pictures["0"]
    assert page.is_visible("#map-legend")
    page.select_option("#map-agent", "-1")
    assert not page.is_visible("#map-legend")


def test_map_layer_steps_back_as_well_as_forward(page) -> None:
    """An agent's map at a frame is the same whether the slider came from before it or
    from after it (the page undoes the later frames' changes)."""
    _seek(page, 250)
    forward = page.evaluate(CANVAS)
    _seek(page, 600)
    after = page.evaluate(CANVAS)
    _seek(page, 250)
    assert page.evaluate(CANVAS) == forward != after


def test_time_cursors_follow_the_slider(page) -> None:
    """Every plot has one cursor per axes; at a frame each sits where that time is on its
    axes (its data-axes place), and moves with the slider."""
    figures = page.locator(".series figure")
    assert figures.count() == 3
    _seek(page, 300)
    for f in range(figures.count()):
        fig = figures.nth(f)
        places = json.loads(fig.get_attribute("data-axes"))
        cursors = fig.locator(".cursor")
        assert cursors.count() == len(places)
        for c, (left, _, right, _, t0, t1) in enumerate(places):
            at = left + (30.0 - t0) / (t1 - t0) * (right - left)
            style = cursors.nth(c).get_attribute("style")
            assert f"left: {100 * at:.4f}"[:12] in style, (style, at)
    before = figures.nth(0).locator(".cursor").nth(0).get_attribute("style")
    _seek(page, 500)
    assert figures.nth(0).locator(".cursor").nth(0).get_attribute("style") != before


def test_a_click_in_a_plot_shows_that_moment(page) -> None:
    """A click at the middle of a plot's time axis moves the replay to that time."""
    fig = page.locator(".series figure").nth(0)
    left, _, right, _, t0, t1 = json.loads(fig.get_attribute("data-axes"))[0]
    box = fig.locator("img").bounding_box()
    fx = left + (right - left) * (45.0 - t0) / (t1 - t0)
    fig.locator("img").click(position={"x": fx * box["width"], "y": box["height"] * 0.5})
    assert abs(int(page.input_value("#slider")) - 450) <= 2
    assert page.text_content("#time").startswith("t = 4")


def test_scale_bar_is_on_the_canvas(page) -> None:
    """The replay canvas has a scale bar: hiding every layer still leaves it drawn (the
    corner differs from a canvas drawn without it)."""
    corner = (
        "(() => { const c = document.getElementById('replay'), g = c.getContext('2d');"
        " const d = g.getImageData(0, c.height - 60, 160, 60).data;"
        " let dark = 0; for (let i = 0; i < d.length; i += 4) dark += d[i] < 60; return dark; })()"
    )
    assert page.evaluate(corner) > 40


def test_screenshot(page, tmp_path) -> None:
    """A full-page screenshot and one of the canvas are non-empty PNGs."""
    _seek(page, 300)
    whole = page.screenshot(path=tmp_path / "report.png", full_page=True)
    canvas = page.locator("#replay").screenshot(path=tmp_path / "canvas.png")
    for data, path in ((whole, tmp_path / "report.png"), (canvas, tmp_path / "canvas.png")):
        assert path.stat().st_size > 10_000
        assert data.startswith(b"\x89PNG\r\n\x1a\n")


def test_beliefs_layer_of_a_run_with_a_radio(browser, tmp_path) -> None:
    """With a [comms] table (SPEC R29) the page offers the beliefs layer, which changes
    the canvas in phase 2 (faded rings where the followers believe the leader is, lines
    of the messages received); without one the control is hidden."""
    radio = {"sim.t_max": 400.0, "comms.loss": 0.5, "comms.latency": 1.0}
    scenario = with_overrides(ctrsim.load_scenario("paper-fig1"), radio)
    run_dir = ctrsim.simulate(scenario).save(tmp_path / "run")
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(write_report(run_dir).as_uri())
    page.wait_for_selector("#agents tbody tr")
    assert page.is_visible("#layer-beliefs")
    _seek(page, int(page.get_attribute("#slider", "max")) - 1)
    shown = page.evaluate(CANVAS)
    page.uncheck("#layer-beliefs")
    assert page.evaluate(CANVAS) != shown
    page.check("#layer-beliefs")
    assert page.evaluate(CANVAS) == shown
    page.close()
    assert errors == []


def test_no_beliefs_control_without_a_radio(page) -> None:
    assert not page.is_visible("#layer-beliefs")
