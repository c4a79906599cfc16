"""What the screen shows at 80x24 and 160x45, on the sample session and on a real recording,
solved once per test session (the text of the screen is asserted, like a snapshot that says
what is wrong).

The real session is Fukuchi's WBDS01 treadmill trial (../shared/data/fukuchi-wbds: no trunk
markers, medial markers in the static trial only), in a folder of symlinks; skipped where
../shared/data is absent. Expected numbers come from the results files (channel cycles, the
sidecar's parameters), never from the browser's helpers.
"""
from __future__ import annotations

import asyncio
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from textual.widgets import DataTable

from gaittool.gait.normative import NormCurve, Normative, NormRange
from gaittool.results.store import read_results
from gaittool.tui.app import GaitBrowser
from gaittool.tui.sessions import discover
from gaittool.tui.widgets import BAND_GLYPH, CurvePlot
from tests.conftest import REPO, shared_file
from tests.tui.screen import screen_lines, screen_text

pytestmark = pytest.mark.slow
SIZES = [(80, 24), (160, 45)]
BRAILLE = re.compile("[\u2801-\u28ff]")            # left: braille dots
BLOCKS = re.compile("[▖▗▘▝▚▞▄▀▌▐▙▛▜▟]")            # right: quarter and half blocks


def _solve(folder: Path) -> Path:
    from gaittool.pipeline import solve_session

    solve_session(folder)
    return folder


@pytest.fixture(scope="session")
def sample_session(tmp_path_factory) -> Path:
    """sample_data/overground solved in a temporary folder (the inputs are symlinks)."""
    folder = tmp_path_factory.mktemp("browse-sample") / "overground"
    folder.mkdir()
    for f in (REPO / "sample_data" / "overground").iterdir():
        if f.suffix == ".toml":
            shutil.copy(f, folder / f.name)
        else:
            (folder / f.name).symlink_to(f)
    return _solve(folder)


@pytest.fixture(scope="session")
def real_session(tmp_path_factory) -> Path:
    """Fukuchi WBDS01: static + 30 s treadmill walk, subject from SOURCES.md (74.3 kg, 1.725 m)."""
    static = shared_file("fukuchi-wbds", "WBDS01static1.c3d")
    walk = shared_file("fukuchi-wbds", "WBDS01walkT01.c3d")
    folder = tmp_path_factory.mktemp("browse-real") / "WBDS01"
    folder.mkdir()
    (folder / static.name).symlink_to(static)
    (folder / walk.name).symlink_to(walk)
    (folder / "session.toml").write_text("[subject]\nmass = 74.3\nheight = 1.725\n")
    return _solve(folder)


def _results(session: Path):
    return read_results(next((session / "gaittool").glob("*.mox")))


def _knee_norm(results) -> Normative:
    """A normative set built here: the trial's own mean knee flexion +- 5 deg, and for every
    parameter a range 5-10 % below the trial's mean (every value is flagged: the widest cells)."""
    cycles = np.vstack([results.channels[f"Rotation {s}KneeFlex"].cycles for s in "LR"])
    ranges = {}
    for name, per_side in results.sidecar["parameters"].items():
        mean = per_side[""][0]
        if mean:
            low, high = sorted((0.90 * mean, 0.95 * mean))
            ranges[name] = NormRange(mean=0.5 * (low + high), sd=0.0, low=low, high=high, unit="")
    return Normative(name="own", curves={"angle:KneeFlex": NormCurve(mean=np.nanmean(cycles, axis=0),
                                                                    sd=np.full(101, 5.0), unit="deg")},
                     parameters=ranges)


async def _settle(app, pilot):
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


def _curves_and_parameters(session: Path, size):
    results = _results(session)

    async def go():
        app = GaitBrowser(discover(session), normative=_knee_norm(results))
        async with app.run_test(size=size) as pilot:
            await _settle(app, pilot)
            plot = app.query_one(CurvePlot)
            first = screen_lines(app)
            rows = range(plot.region.y, plot.region.y + plot.region.height)
            plot_text = "\n".join(first[y][plot.region.x:plot.region.right] for y in rows)
            await pilot.press("tab", "down")
            await pilot.pause()
            after_down = screen_text(app)
            await pilot.press("2")
            await pilot.pause()
            table = app.query_one("#params-table", DataTable)
            columns = tuple(str(c.label) for c in table.columns.values())
            cells = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
            return first, plot_text, after_down, screen_lines(app), columns, cells, table.region

    return results, run(go())


def run(coro):
    return asyncio.run(coro)


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("which", ["sample", "real"])
def test_curves_show_left_and_right_by_glyph_with_the_band_and_down_moves_on(which, size, request):
    session = request.getfixturevalue(f"{which}_session")
    results, (first, plot_text, after_down, *_ ) = _curves_and_parameters(session, size)
    screen = "\n".join(first)
    assert "Knee flexion (deg)" in screen
    n = {s: len(results.channels[f"Rotation {s}KneeFlex"].cycles) for s in "LR"}
    assert f"L n={n['L']}" in screen and f"R n={n['R']}" in screen       # the legend, under the plot
    assert f"L n={n['L']}" not in plot_text
    assert BRAILLE.search(plot_text) and BLOCKS.search(plot_text)          # two glyph families, not colour alone
    assert plot_text.count(BAND_GLYPH) > 20 and "norm ±1SD" in screen
    assert "Ankle dorsiflexion (deg)" in after_down and "Knee flexion (deg)" not in after_down


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("which", ["sample", "real"])
def test_parameters_show_left_right_and_both_for_every_row_uncut(which, size, request):
    session = request.getfixturevalue(f"{which}_session")
    results, (*_, lines, columns, cells, region) = _curves_and_parameters(session, size)
    params = results.sidecar["parameters"]
    speed = params["walking_speed"]
    if size[0] < 100:
        assert columns == ("Parameter (unit), norm", "Side", "Mean ± SD (n)")
        assert len(cells) == 3 * len(params)
        assert [r[1] for r in cells] == ["Left", "Right", "Both"] * len(params)
        assert cells[2][2].startswith(f"{speed[''][0]:.3g} ± ") and cells[2][2].endswith("↑")  # walking speed, both
        assert any(c[0].startswith("norm ") for c in cells[:3])                    # its normal range, under the name
        visible = [r for r in cells][: region.height - 1]
        for row, line in zip(visible, lines[region.y + 1:]):
            for cell in row:
                assert cell in line, (cell, line)                                  # nothing cut on screen
    else:
        assert columns == ("Parameter", "Left", "Right", "Both", "Normal", "Flag")
        assert len(cells) == len(params)
        header = lines[region.y]
        assert all(word in header for word in ("Left", "Right", "Both", "Normal"))
        for row, line in zip(cells, lines[region.y + 1:]):
            for cell in row[:5]:
                assert cell in line, (cell, line)
        assert cells[0][3].startswith(f"{speed[''][0]:.3g} ± ")


def test_real_session_without_trunk_markers_says_not_tracked_and_names_quality_in_words(real_session):
    async def go():
        app = GaitBrowser(discover(real_session))
        async with app.run_test(size=(80, 24)) as pilot:
            await _settle(app, pilot)
            listed = screen_text(app)
            await pilot.press("slash", *"trunk tilt", "enter")
            await pilot.pause()
            plot = app.query_one(CurvePlot)
            trunk = (plot.curve.key, plot.curve.sides, screen_text(app))
            await pilot.press("4")
            await pilot.pause()
            table = app.query_one("#quality-table", DataTable)
            quality = {str(table.get_row_at(i)[0]).replace("\n", " "): str(table.get_row_at(i)[1]).replace("\n", " ")
                       for i in range(table.row_count)}
            return listed, trunk, quality, screen_text(app)

    listed, (key, sides, trunk_screen), quality, quality_screen = run(go())
    assert "not tracked" in listed
    assert key == "angle:TrunkTilt" and sides == () and "Trunk tilt: not tracked" in trunk_screen
    assert "LMEK" not in quality["marker gaps"] and "LMEK" in quality["calibration-only markers"]
    assert not any("_" in item for item in quality)
    assert "pelvis_residuals" not in quality_screen and "gaps 4500" not in quality_screen
