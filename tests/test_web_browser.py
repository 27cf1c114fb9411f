"""The tuning page in a real browser: Playwright driving Debian's Chromium.

The server runs in a thread on a free port; the page must load without a console error, the
response-time slider must give the gains tune_for computes, the linear plots must redraw
within 150 ms by the page's own measurement, pin and export must work, and a bad value typed
into a field must get a message while the page keeps working. Skipped when chromium is not
installed, unless ROBUSTPID_REQUIRE_BROWSER=1 (CI), which makes that a failure.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

REQUIRED = os.environ.get("ROBUSTPID_REQUIRE_BROWSER") == "1"
CHROMIUM = shutil.which("chromium")


def _need(condition: bool, why: str) -> None:
    if not condition:
        if REQUIRED:
            pytest.fail(f"ROBUSTPID_REQUIRE_BROWSER=1 but {why}")
        pytest.skip(why)


_need(CHROMIUM is not None, "chromium is not installed (apt-get install chromium)")
for _module in ("playwright", "starlette", "uvicorn", "plotly", "control"):
    try:
        __import__(_module)
    except ImportError:
        _need(False, f"{_module} is not installed")

from playwright.sync_api import Page, sync_playwright  # noqa: E402

from robustpid import PID  # noqa: E402
from robustpid.tuning import tune_for  # noqa: E402
from robustpid.web import WebServer, plant_target  # noqa: E402
from robustpid.web.compute import Target, bandwidth_for  # noqa: E402

ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
#: the page's panels (one Plotly figure): the step responses (linear, simulation), load,
#: control, Bode magnitude and phase, Nyquist
PANELS = ("step", "sim", "load", "control", "mag", "phase", "nyquist")
#: the page's own measured redraw of the linear plots must stay within this [ms]
REDRAW_BUDGET_MS = 150.0


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def pendulum() -> Iterator[tuple[Target, str]]:
    target = plant_target("pendulum")
    server = WebServer(target)
    url = server.start()
    yield target, url
    server.stop()


def _wait(page: Page, expression: str, timeout_s: float = 60.0) -> Any:
    # poll with page.evaluate: the page's CSP forbids the eval that wait_for_function uses
    deadline = time.monotonic() + timeout_s
    while True:
        value = page.evaluate(expression)
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(expression)
        time.sleep(0.03)


IDLE = (
    "window.robustpidPage.ready && Object.values(window.robustpidPage.state.pending)"
    ".every((p) => !p) && window.robustpidPage.state.nonlinear !== null"
    " && window.robustpidPage.state.robust !== null"
)


class Console:
    def __init__(self, page: Page) -> None:
        self.problems: list[str] = []
        page.on("console", self._console)
        page.on("pageerror", lambda exc: self.problems.append(f"pageerror: {exc}"))
        page.on("requestfailed", lambda req: self.problems.append(f"failed: {req.url}"))

    def _console(self, msg: Any) -> None:
        if msg.type in ("error", "warning"):
            self.problems.append(f"{msg.type}: {msg.text}")


@pytest.fixture
def page(browser: Any, pendulum: tuple[Target, str]) -> Iterator[tuple[Page, Console]]:
    context = browser.new_context(viewport={"width": 1500, "height": 1050}, accept_downloads=True)
    pg = context.new_page()
    console = Console(pg)
    external: list[str] = []
    # nothing may come from the network: every request goes to the page's own server
    pg.route(
        "**/*",
        lambda route: (
            route.continue_()
            if route.request.url.startswith(pendulum[1])
            else (external.append(route.request.url), route.abort())
        ),
    )
    pg.goto(pendulum[1])
    _wait(pg, IDLE)
    yield pg, console
    assert external == []
    context.close()


def _state(page: Page) -> dict[str, Any]:
    return dict(page.evaluate("JSON.parse(JSON.stringify(window.robustpidPage.state))"))


def _move(page: Page, slider: str, position: int) -> None:
    before = page.evaluate("window.robustpidPage.timings.length")
    page.locator(f"#{slider}").fill(str(position))
    _wait(page, f"window.robustpidPage.timings.length > {before}")
    _wait(page, IDLE)


def test_the_page_loads_and_draws_every_plot_without_a_console_error(
    page: tuple[Page, Console],
) -> None:
    pg, console = page
    for panel in PANELS:
        names = pg.evaluate(f"window.robustpidPage.traces('{panel}')")
        assert "linear model" in names or "simulation (limits, slew, noise)" in names, panel
    rows = pg.locator("#figures tbody tr").count()
    assert rows >= 7
    assert "…" not in pg.locator("#figures tbody").inner_text()  # every figure arrived
    assert console.problems == []


def test_the_response_time_slider_gives_tune_for_s_gains(
    page: tuple[Page, Console], pendulum: tuple[Target, str]
) -> None:
    pg, console = page
    target = pendulum[0]
    start = _state(pg)["gains"]
    _move(pg, "tau-slider", 560)  # slower than the nominal design: feasible
    state = _state(pg)
    want = tune_for(
        target.spec,
        bandwidth_rad_s=bandwidth_for(state["tau"]),
        phase_margin_deg=state["pm"],
    )
    got = state["gains"]
    assert got["kp"] != start["kp"]
    for key in ("kp", "ki", "kd"):
        assert got[key] == pytest.approx(getattr(want, key), rel=1e-9)
        shown = float(pg.locator(f"#{key}").input_value())
        assert shown == pytest.approx(getattr(want, key), rel=1e-5)
    assert got["d_cutoff_hz"] == pytest.approx(want.d_cutoff_hz, rel=1e-9)
    assert console.problems == []


@pytest.mark.realtime
def test_the_linear_plots_redraw_within_150_ms(page: tuple[Page, Console]) -> None:
    # the median of ten slider moves, in up to three rounds: a shared machine's momentary load
    # (another test's process, a CI neighbour) can slow one round, not the page
    pg, console = page
    medians = []
    for _ in range(3):
        for position in (520, 540, 560, 540, 520, 500, 480, 500, 520, 540):
            _move(pg, "kp-slider", position)
        timings = pg.evaluate("window.robustpidPage.timings")
        moves = [t["ms"] for t in timings[-10:]]
        assert all(math.isfinite(ms) and ms > 0 for ms in moves)
        medians.append(statistics.median(moves))
        if medians[-1] <= REDRAW_BUDGET_MS:
            break
    shown = pg.locator("#timing").inner_text()
    assert "linear redraw" in shown
    assert min(medians) <= REDRAW_BUDGET_MS, medians
    assert console.problems == []


def test_pin_keeps_one_design_to_compare_with_the_next(page: tuple[Page, Console]) -> None:
    pg, console = page
    pinned_kp = _state(pg)["gains"]["kp"]
    pg.click("#pin")
    _move(pg, "kp-slider", 620)
    state = _state(pg)
    assert state["pinned"]["gains"]["kp"] == pinned_kp != state["gains"]["kp"]
    for panel in PANELS:
        names = pg.evaluate(f"window.robustpidPage.traces('{panel}')")
        assert "pinned" in names, panel
    assert pg.locator("th.pinned-col").is_visible()
    pinned_cells = pg.locator("#figures tbody td.pinned-col").all_inner_texts()
    assert any(c.strip() not in ("", "–", "…") for c in pinned_cells)
    pg.click("#unpin")
    _wait(pg, "window.robustpidPage.state.pinned === null")
    assert "pinned" not in pg.evaluate("window.robustpidPage.traces('mag')")
    assert console.problems == []


def test_export_gives_the_pid_line_and_the_json(page: tuple[Page, Console], tmp_path: Path) -> None:
    pg, console = page
    gains = _state(pg)["gains"]
    python = pg.locator("#export-python").input_value()
    line = python.splitlines()[-1]
    assert line.startswith("pid = PID(")
    pid = eval(line.split("=", 1)[1], {"PID": PID})  # the test's own check of the shown line
    assert (pid.kp, pid.ki, pid.kd) == (gains["kp"], gains["ki"], gains["kd"])
    data = json.loads(pg.locator("#export-json").input_value())
    assert data["kp"] == gains["kp"] and data["derivative_cutoff_hz"] == gains["d_cutoff_hz"]
    with pg.expect_download() as info:
        pg.click("#download-json")
    path = tmp_path / "gains.json"
    info.value.save_as(path)
    assert json.loads(path.read_text()) == data
    assert console.problems == []


@pytest.mark.parametrize(
    ("field", "text", "words"),
    [
        ("kp", "abc", "kp must be a number"),
        ("ki", "-2", "ki must be >= 0"),
        ("d_cutoff_hz", "1e6", "Nyquist"),
        ("output_rate_limit", "0", "output_rate_limit must be > 0"),
        ("tau", "nan", "response_time_s must be a number, got 'nan'"),
        ("pm", "1e999", "phase_margin_deg must be a number"),
        ("pm", "95", "phase_margin_deg must be >= 20 and <= 85"),
    ],
)
def test_a_bad_value_gets_a_message_and_the_page_keeps_working(
    page: tuple[Page, Console], field: str, text: str, words: str
) -> None:
    pg, console = page
    before = _state(pg)["gains"]
    pg.fill(f"#{field}", text)
    pg.press(f"#{field}", "Enter")
    message = pg.locator(f"#{field}-msg")
    _wait(pg, f"document.getElementById('{field}-msg').textContent.length > 0")
    assert words in message.inner_text()
    assert "invalid" in (pg.locator(f"#{field}").get_attribute("class") or "")
    assert _state(pg)["gains"] == before  # nothing was taken from the bad value
    # the page still works: a good value clears the message and redraws
    _move(pg, "kp-slider", 530)
    if field in ("kp", "ki", "d_cutoff_hz"):
        assert message.inner_text() == ""
    pg.fill("#kp", "3.5")
    pg.press("#kp", "Enter")
    _wait(pg, "window.robustpidPage.state.gains.kp === 3.5")
    _wait(pg, IDLE)
    assert pg.locator("#kp-msg").inner_text() == ""
    assert [p for p in console.problems if "400" not in p and "422" not in p] == []


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["altitude", "dc_motor"])
def test_the_other_plants_pages_work(browser: Any, plant: str, tmp_path: Path) -> None:
    server = WebServer(plant_target(plant))
    url = server.start()
    try:
        context = browser.new_context(viewport={"width": 1500, "height": 1050})
        pg = context.new_page()
        console = Console(pg)
        pg.goto(url)
        _wait(pg, IDLE)
        _move(pg, "kp-slider", 540)
        assert pg.locator("#target-label").inner_text().startswith(plant.split("_")[0])
        pg.screenshot(path=str(tmp_path / f"{plant}.png"), full_page=True)
        assert console.problems == []
        context.close()
    finally:
        server.stop()
