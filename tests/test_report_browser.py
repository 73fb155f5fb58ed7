"""Report pages in a real headless browser (Debian's Chromium, driven by Playwright).

What is checked is what a user sees: the page loads with no console error, the
3-D view draws the sheet (pixels of a screenshot), a real mouse hover on the
fields plot marks the same ruling in the 3-D view and the pattern, and the page
renders the same with the network blocked. Skipped, with the reason, where no
Chromium is installed (``.ci/run`` installs it with apt-get).
"""

from __future__ import annotations

import io
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_report import run_cheap_sweep
from typer.testing import CliRunner

from foldopt.cli import app
from foldopt.store import read_result

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
Image = pytest.importorskip("PIL.Image")

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    pytest.skip("no Chromium on this machine (apt-get install chromium; .ci/run does)",
                allow_module_level=True)

#: Headless on a closed network: no GPU, nothing phoning home.
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1400, "height": 1000}
runner = CliRunner()


@pytest.fixture(scope="module")
def playwright():
    with sync_api.sync_playwright() as p:
        yield p


class Browser:
    """One Chromium with a fresh profile; ``offline`` blocks every network request."""

    def __init__(self, playwright, profile: Path, *, offline: bool = False) -> None:
        self.context = playwright.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport=VIEWPORT)
        self.requests: list[str] = []
        self.context.on("request", lambda r: self.requests.append(r.url))
        if offline:
            self.context.route("**/*", lambda route: route.abort()
                               if not route.request.url.startswith("file:")
                               else route.continue_())
            self.context.set_offline(True)

    def open(self, path: Path, plots: int):
        page = self.context.new_page()
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(path.resolve().as_uri(), timeout=120_000)
        page.wait_for_function(
            f"document.querySelectorAll('.js-plotly-plot').length >= {plots} && "
            "Array.from(document.querySelectorAll('.js-plotly-plot'))"
            ".every(gd => gd._fullLayout)", timeout=120_000)
        page.wait_for_timeout(800)  # the WebGL frame after the last layout
        return page, errors

    def close(self) -> None:
        self.context.close()


@pytest.fixture(scope="module")
def browser(playwright, tmp_path_factory):
    b = Browser(playwright, tmp_path_factory.mktemp("profile"))
    yield b
    b.close()


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def sheet_pixels(img: np.ndarray) -> float:
    """Fraction of strongly coloured pixels (the surface's colour scale; axes, labels
    and backgrounds are grey or white)."""
    return float(np.mean((img.max(axis=2) - img.min(axis=2)) > 60))


def magenta_pixels(img: np.ndarray) -> int:
    """Pixels of the link marker's colour (#ff00ff, which no colour scale uses)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 190) & (b > 190) & (g < 110)))


@pytest.fixture(scope="module")
def result_page(real_small_result_h5, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("page")
    source = folder / "small-natural.h5"
    shutil.copy(real_small_result_h5, source)
    res = runner.invoke(app, ["report", str(source)])
    assert res.exit_code == 0, res.output
    return source.with_suffix(".html")


@pytest.fixture(scope="module")
def first_load(browser, result_page):
    """The result page opened once (a load costs seconds): its console errors, the
    requests it made and its screenshot as first drawn, then the page to act on."""
    browser.requests.clear()
    page, errors = browser.open(result_page, plots=3)
    shot = pixels(page.screenshot(full_page=True))
    requests = list(browser.requests)
    yield {"page": page, "errors": errors, "shot": shot, "requests": requests}
    page.close()


def hover_fields(page, fraction: float) -> dict:
    """Move the real mouse over the top row of the fields plot at ``fraction`` of its s
    range; return where (pixels and s)."""
    page.locator("#fields").scroll_into_view_if_needed()
    page.wait_for_timeout(200)
    at = page.evaluate("""(f) => {
      const gd = document.getElementById('fields');
      const r = gd.querySelector('.draglayer .xy .nsewdrag').getBoundingClientRect();
      const xa = gd._fullLayout.xaxis;
      const s = xa.range[0] + f * (xa.range[1] - xa.range[0]);
      return {x: r.left + xa.l2p(s), y: r.top + r.height / 2, s: s};
    }""", fraction)
    page.mouse.move(at["x"] - 30, at["y"])
    page.mouse.move(at["x"], at["y"], steps=4)
    page.wait_for_function("document.body.getAttribute('data-marked') !== null",
                           timeout=10_000)
    page.wait_for_timeout(500)
    return at


def test_result_page_draws_and_the_hover_marks_the_ruling(first_load, real_small_result_h5):
    page, errors = first_load["page"], first_load["errors"]
    folded = page.locator("#folded")
    folded.scroll_into_view_if_needed()
    before = pixels(folded.screenshot())
    assert sheet_pixels(before) > 0.05, "the 3-D view drew no coloured sheet"
    assert magenta_pixels(before) == 0
    pattern_before = pixels(page.locator("#pattern").screenshot())

    # Hovering the sheet reads the colour field there (plotly shows "-" for a value it
    # cannot look up: see figures.MAX_GRID_RATIO).
    box = folded.bounding_box()
    labels = []
    for fx, fy in ((0.5, 0.5), (0.4, 0.55), (0.6, 0.45), (0.35, 0.4)):
        page.mouse.move(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
        page.wait_for_timeout(400)
        labels += page.evaluate("Array.from(document.querySelectorAll('#folded .hovertext'))"
                                ".map(e => e.textContent)")
    assert any(re.search(r"principal curvature .* = -?\d", s) for s in labels), labels

    at = hover_fields(page, 0.3)
    c, i = map(int, page.evaluate("document.body.getAttribute('data-marked')").split(":"))
    result = read_result(real_small_result_h5)
    f = result.solution.fields
    assert c == 0 and abs(f.s[i] - at["s"]) <= 1.01 * (f.s[1] - f.s[0])

    # The marker traces hold exactly ruling i of both sides (5 significant digits).
    markers = page.evaluate("""() => ['folded', 'pattern'].map(id =>
      document.getElementById(id).data.filter(t => t.meta && t.meta.role === 'marker')
        .map(t => [t.x, t.y, t.z || null]))""")
    (x3, y3, z3), = markers[0]
    (x2, y2, _), = markers[1]
    for k, name in enumerate(("left", "right")):
        side = result.solution.side(name)
        a3, b3 = f.crease_xyz[i], f.crease_xyz[i] + side.v_exit[i] * side.ruling_xyz[i]
        a2, b2 = f.crease_xy[i], f.crease_xy[i] + side.v_exit[i] * side.ruling_xy[i]
        got3 = np.array([x3[3 * k:3 * k + 2], y3[3 * k:3 * k + 2], z3[3 * k:3 * k + 2]]).T
        got2 = np.array([x2[3 * k:3 * k + 2], y2[3 * k:3 * k + 2]]).T
        np.testing.assert_allclose(got3, [a3, b3], rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(got2, [a2, b2], rtol=1e-4, atol=1e-5)

    # ... and the user sees it: magenta in both views, and the readout names it.
    folded.scroll_into_view_if_needed()
    after = pixels(folded.screenshot())
    assert magenta_pixels(after) > 30, "no marked ruling visible in the 3-D view"
    pattern_after = pixels(page.locator("#pattern").screenshot())
    assert magenta_pixels(pattern_after) > 30 > magenta_pixels(pattern_before)
    readout = page.locator("#readout-0").inner_text()
    assert f"{f.s[i]:.4g}"[:4] in readout and "exits through" in readout

    # The colour menu switches the field; the baseline toggles on from the legend.
    page.locator("#folded .updatemenu-header").click()
    page.locator("#folded .updatemenu-dropdown-button", has_text="ruling energy").click()
    page.wait_for_timeout(500)
    title = page.evaluate(
        "document.getElementById('folded')._fullLayout.coloraxis.colorbar.title.text")
    assert title.startswith("ruling energy")
    assert sheet_pixels(pixels(folded.screenshot())) > 0.05
    page.locator("#folded .legend .traces", has_text="planar-uniform baseline").click()
    page.wait_for_timeout(500)
    visible = page.evaluate("""() => document.getElementById('folded')._fullData
      .filter(t => t.legendgroup === 'baseline').map(t => t.visible)""")
    assert visible and all(v is True for v in visible)
    assert errors == []


def test_page_is_self_contained(playwright, first_load, result_page, tmp_path):
    """Open, the page asked for nothing but the file itself; with the network blocked
    it draws the same."""
    assert first_load["errors"] == []
    asked = first_load["requests"]
    assert asked and [u for u in asked if not u.startswith(("file:", "data:", "blob:"))] == []
    offline = Browser(playwright, tmp_path / "profile", offline=True)
    try:
        page, errors = offline.open(result_page, plots=3)
        blocked = pixels(page.screenshot(full_page=True))
        page.close()
    finally:
        offline.close()
    assert errors == []
    shot = first_load["shot"]
    assert blocked.shape == shot.shape
    differ = np.mean(np.abs(blocked - shot).max(axis=2) > 8)
    assert differ < 0.002, f"{differ:.2%} of the pixels differ with the network blocked"


@pytest.fixture(scope="module")
def sweep_page(tmp_path_factory) -> Path:
    """A sweep's page, with plotly.js in a folder beside it (``--assets``)."""
    folder = tmp_path_factory.mktemp("sweep")
    res = runner.invoke(app, ["report", str(run_cheap_sweep(folder)), "-o",
                              str(folder / "kg.html"),
                              "--assets", str(folder / "js")])
    assert res.exit_code == 0, res.output
    return folder / "kg.html"


def test_sweep_page_shows_each_point_and_names_the_failed(browser, sweep_page):
    page, errors = browser.open(sweep_page, plots=2)
    try:
        page.wait_for_function("document.body.getAttribute('data-point') === '0'")
        view = page.locator("#point-view")
        view.scroll_into_view_if_needed()
        assert sheet_pixels(pixels(view.screenshot())) > 0.03
        # a click on a map cell shows that point (gamma0 = pi/2, width 0.4: point 2)
        page.locator("#maps").scroll_into_view_if_needed()
        cell = page.evaluate("""() => {
          const gd = document.getElementById('maps');
          const r = gd.querySelector('.draglayer .xy .nsewdrag').getBoundingClientRect();
          const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
          return {x: r.left + xa.l2p(1), y: r.top + ya.l2p(0)};
        }""")
        page.mouse.click(cell["x"], cell["y"])
        page.wait_for_function("document.body.getAttribute('data-point') === '2'",
                               timeout=10_000)
        info = page.locator("#point-info").inner_text()
        assert "gamma0=1.5708" in info and "width=0.4" in info
        # a failed point, chosen in the selector, says why it has no shape
        page.locator("#point-select").select_option("1")
        page.wait_for_function("document.body.getAttribute('data-point') === '1'")
        empty = page.locator("#point-empty")
        assert empty.is_visible() and "self-intersects" in empty.inner_text()
        assert errors == []
    finally:
        page.close()


def test_the_page_of_a_closed_result_draws(browser, tmp_path):
    """A circle folded in an annulus: the page loads without errors and draws the folded
    band and the flat pattern (the pattern's two edge circles and the crease)."""
    from foldopt.pipeline import run
    from foldopt.spec import load_spec
    from foldopt.store import write_result

    config = Path(__file__).resolve().parents[1] / "configs" / "annulus_circle.yaml"
    source = write_result(run(load_spec(config)), tmp_path / "annulus.h5")
    res = runner.invoke(app, ["report", str(source)])
    assert res.exit_code == 0, res.output
    page, errors = browser.open(source.with_suffix(".html"), plots=3)
    try:
        assert errors == []
        assert sheet_pixels(pixels(page.locator("#folded").screenshot())) > 0.05
        outlines = page.evaluate("""() => document.getElementById('pattern').data
          .filter(t => t.name === 'sheet outline').length""")
        assert outlines == 2
    finally:
        page.close()


# --- a pattern of several creases (issue 13: the page shows every crease and strip) ---


@pytest.fixture(scope="module")
def pattern_page(small_pleat_h5, tmp_path_factory) -> Path:
    source = tmp_path_factory.mktemp("pattern-page") / "pleat.h5"
    shutil.copy(small_pleat_h5, source)
    res = runner.invoke(app, ["report", str(source)])
    assert res.exit_code == 0, res.output
    return source.with_suffix(".html")


def test_pattern_page_marks_the_ruling_of_the_crease_hovered(browser, pattern_page,
                                                             small_pleat_h5):
    """Every crease has its fields plot and readout; hovering the valley crease 1's plot
    marks its ruling in both views (crease 1's rulings as the result file has them), its
    readout gives that ruling's fold angle unsigned (as the creases table does), and
    crease 0's marker stays empty."""
    page, errors = browser.open(pattern_page, plots=5)  # 3-D, pattern, 3 x fields
    assert not errors, errors
    result = read_result(small_pleat_h5)
    names = [t["name"] for t in page.evaluate(
        "document.getElementById('folded').data.map(t => ({name: t.name}))")]
    assert {"crease 0 (mountain)", "crease 1 (valley)", "crease 2 (mountain)"} <= set(names)
    assert names.count("rulings") == 4  # every strip's rulings, drawn ...
    # the pattern draws its mountains red and its valley blue (MV_COLORS), not black
    drawn = pixels(page.locator("#pattern").screenshot())
    r, g, b = drawn[..., 0], drawn[..., 1], drawn[..., 2]
    assert np.sum((r > 170) & (g < 60) & (b < 60)) > 200  # #d00000
    assert np.sum((r < 60) & (g > 50) & (g < 100) & (b > 170)) > 100  # #0050d0, not #0072B2
    assert page.evaluate("document.getElementById('folded').data.filter(t => t.name === "
                         "'rulings' && t.showlegend !== false).length") == 1  # ... named once
    # its top row in sight (the plot is taller than the window)
    page.evaluate("document.getElementById('fields-1').scrollIntoView({block: 'start'})")
    page.wait_for_timeout(300)
    at = page.evaluate("""() => {
      const gd = document.getElementById('fields-1');
      const r = gd.querySelector('.draglayer .xy .nsewdrag').getBoundingClientRect();
      const xa = gd._fullLayout.xaxis;
      const s = xa.range[0] + 0.4 * (xa.range[1] - xa.range[0]);
      return {x: r.left + xa.l2p(s), y: r.top + r.height / 2, s: s};
    }""")
    for attempt in range(3):  # on a loaded machine plotly can miss the first hover
        page.mouse.move(at["x"] - 30, at["y"])
        page.mouse.move(at["x"], at["y"], steps=4)
        try:
            page.wait_for_function("document.body.getAttribute('data-marked') !== null",
                                   timeout=10_000)
            break
        except Exception:
            if attempt == 2:
                raise
    page.wait_for_timeout(500)
    c, i = map(int, page.evaluate("document.body.getAttribute('data-marked')").split(":"))
    crease = result.creases[1]
    assert crease.assignment == "V" and crease.sign == -1
    f = crease.solution.fields
    assert c == 1 and abs(f.s[i] - at["s"]) <= 1.01 * (f.s[1] - f.s[0])
    markers = page.evaluate("""() =>
      document.getElementById('folded').data.filter(t => t.meta && t.meta.role === 'marker')
        .map(t => [t.x || [], t.y || [], t.z || []])""")
    assert len(markers) == 3 and len(markers[0][0]) == 0  # crease 0's marker: nothing
    x3, y3, z3 = markers[1]
    side = crease.solution.right  # crease 1's own rulings: strip 2
    a3, b3 = f.crease_xyz[i], f.crease_xyz[i] + side.v_exit[i] * side.ruling_xyz[i]
    got = np.array([x3[:2], y3[:2], z3[:2]]).T
    np.testing.assert_allclose(got, [a3, b3], rtol=1e-4, atol=1e-5)
    readout = " ".join(page.locator("#readout-1").inner_text().split())
    degrees = float(f"{float(f'{np.degrees(-f.gamma[i]):.5g}'):.4g}")  # compact, then fmt
    assert degrees > 0 and f"fold angle γ (°) {degrees:g}" in readout, readout
    assert "exits through" in readout
    folded = page.locator("#folded")
    folded.scroll_into_view_if_needed()
    assert magenta_pixels(pixels(folded.screenshot())) > 30
    page.close()
