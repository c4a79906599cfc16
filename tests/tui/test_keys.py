"""Keyboard use of the browser, headless with textual's pilot: focus order, channel and cycle
keys, comparison, zoom and pan, normative bands, quitting while a file is read.

Expectations come from the fixture arrays (numpy over their cycles and samples) and from the
synthetic normative set built here, never from the app's own helpers.
"""
from __future__ import annotations

import asyncio
import threading

import numpy as np
import pytest

from gaittool.gait.normative import NormCurve, Normative
from gaittool.tui.app import GaitBrowser
from gaittool.tui.sessions import tree_from_results
from gaittool.tui.widgets import BAND_GLYPH, SIDE_STYLES, CurvePlot
from tests.tui.screen import screen_lines, screen_text
from tests.tui.synthetic import PCT, TEMPLATES


def run(coro):
    return asyncio.run(coro)


async def settle(app, pilot):
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


def drawn(plot: CurvePlot) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """(x, y, marker) of every series handed to plotext."""
    m = plot.plt.monitor
    out = []
    for x, y, mk in zip(m.x, m.y, m.marker):
        marks = set(mk) if isinstance(mk, (list, tuple)) else {mk}
        assert len(marks) == 1                       # one glyph per series
        out.append((np.asarray(x, float), np.asarray(y, float), marks.pop()))
    return out


def test_tab_moves_between_panes_and_down_moves_the_plot_to_the_next_channel(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            assert app.focused is app.query_one("#trials") and plot.curve.key == "angle:KneeFlex"
            order = []
            for _ in range(3):
                await pilot.press("tab")
                order.append(app.focused.id)
            assert order == ["channels", "plot", "trials"]          # the tab bar and the filter are skipped
            await pilot.press("tab", "down")
            await pilot.pause()
            assert app.current_key == "memory/walk01"               # Down moved in the channel list, not the trials
            ankle = trials[0].channels
            assert plot.curve.key == "angle:AnkleFlex" and plot.curve.name == "Ankle dorsiflexion"
            for side in "LR":
                expect = np.mean(ankle[f"Rotation {side}AnkleFlex"].cycles, axis=0)
                assert any(len(y) == 101 and np.allclose(y, expect, atol=1e-9) for _, y, _ in drawn(plot))
            await pilot.press("down")                               # past the KINETICS header
            await pilot.pause()
            assert plot.curve.key == "moment:KneeFlex"
            await pilot.press("up", "up")
            await pilot.pause()
            assert plot.curve.key == "angle:KneeFlex"

    run(go())


def test_left_and_right_are_told_apart_by_glyph_and_the_legend_is_under_the_plot(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            ch = trials[0].channels
            markers = {}
            for x, y, marker in drawn(plot):
                for side in "LR":
                    if len(y) == 101 and np.allclose(y, ch[f"Rotation {side}KneeFlex"].cycles.mean(axis=0)):
                        markers[side] = marker
            assert markers == {"L": SIDE_STYLES["L"][0], "R": SIDE_STYLES["R"][0]} and markers["L"] != markers["R"]
            assert not any(plot.plt.monitor.label)                  # no plotext legend box on the curves
            caption = str(app.query_one("#plot-caption").render())
            assert f"{SIDE_STYLES['L'][1]} L n=5" in caption and f"{SIDE_STYLES['R'][1]} R n=5" in caption
            lines = screen_lines(app)
            plot_rows = range(plot.region.y, plot.region.y + plot.region.height)
            assert not any("n=5" in lines[y] for y in plot_rows)                 # the legend is not in the plot

    run(go())


def test_arrows_step_through_single_cycles(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            left = trials[0].channels["Rotation LKneeFlex"].cycles
            right = trials[0].channels["Rotation RKneeFlex"].cycles
            await pilot.press("tab", "right")
            await pilot.pause()
            assert app.highlight == ("L", 0)
            assert any(mk == "●" and np.allclose(y, left[0]) for _, y, mk in drawn(plot))
            await pilot.press(*["right"] * 5)                        # the 5 left cycles, then the right ones
            await pilot.pause()
            assert app.highlight == ("R", 0)
            assert any(mk == "●" and np.allclose(y, right[0]) for _, y, mk in drawn(plot))
            assert "R cycle 1/5" in str(app.query_one("#plot-caption").render())
            await pilot.press("left", *["right"] * 5, "right")      # ... and round to none
            await pilot.pause()
            assert app.highlight is None
            await pilot.press("left")
            await pilot.pause()
            assert app.highlight == ("R", 4)

    run(go())


def test_compare_key_overlays_the_pinned_trial_with_its_own_glyphs(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            await pilot.press("x", "right_square_bracket")
            await pilot.pause()
            assert app.compare_key == "memory/walk01" and app.current_key == "memory/walk02"
            assert plot.curve.trial == "walk02" and plot.compare.trial == "walk01"
            series = drawn(plot)
            for i, (trial, marks) in enumerate(((trials[1], ("braille", "hd")), (trials[0], ("•", "+")))):
                for side, marker in zip("LR", marks):
                    expect = trial.channels[f"Rotation {side}KneeFlex"].cycles.mean(axis=0)
                    assert any(mk == marker and np.allclose(y, expect) for _, y, mk in series), (trial.name, side)
            caption = str(app.query_one("#plot-caption").render())
            assert caption.index("walk02:") < caption.index("walk01:")
            assert "• L n=5" in caption and "+ R n=5" in caption
            await pilot.press("left_square_bracket", "x")           # back on walk01, unpin it
            await pilot.pause()
            assert app.compare_key is None and plot.compare is None

    run(go())


def test_compare_given_at_start_as_with_browse_a_b(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials), compare="memory/walk02")
        async with app.run_test(size=(160, 45)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            assert plot.curve.trial == "walk01" and plot.compare.trial == "walk02"
            assert "⇄ walk02" in screen_text(app)

    run(go())


def test_time_plot_zooms_and_pans(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            data = trials[0].channels["Rotation LKneeFlex"].data
            end = (len(data) - 1) / 100.0
            await pilot.press("t", "plus")
            await pilot.pause()
            assert plot.curve.mode == "time"
            assert app.time_window == pytest.approx((end / 4, 3 * end / 4))        # half the trial, centred
            x, y, _ = drawn(plot)[0]
            assert x.min() >= end / 4 - 1e-9 and x.max() <= 3 * end / 4 + 1e-9
            i = np.flatnonzero((np.arange(len(data)) / 100.0 >= end / 4) & (np.arange(len(data)) / 100.0 <= 3 * end / 4))
            np.testing.assert_allclose(y, data[i])
            await pilot.press("greater_than_sign")
            await pilot.pause()
            assert app.time_window == pytest.approx((end / 4 + end / 8, 3 * end / 4 + end / 8))
            await pilot.press("greater_than_sign", "greater_than_sign")                 # stops at the end
            await pilot.pause()
            assert app.time_window == pytest.approx((end / 2, end))
            await pilot.press("0")
            await pilot.pause()
            assert app.time_window is None and len(drawn(plot)[0][1]) == len(data)

    run(go())


def _knee_band(width: float) -> Normative:
    """A normative set built here: the knee template +- ``width`` deg (tests/gait/test_normative.py builds sets the same way)."""
    _, unit, f = TEMPLATES["KneeFlex"]
    return Normative(name="test norm", curves={"angle:KneeFlex": NormCurve(mean=f(PCT), sd=np.full(101, width), unit=unit)})


def test_normative_band_is_drawn_between_mean_minus_and_plus_one_sd(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials), normative=_knee_band(3.0))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            band = [(x, y) for x, y, mk in drawn(plot) if mk == BAND_GLYPH]
            assert len(band) == 1
            x, y = band[0]
            mean = TEMPLATES["KneeFlex"][2](x)
            assert np.all(y >= mean - 3.0 - 1e-9) and np.all(y <= mean + 3.0 + 1e-9)
            assert y.max() - y.min() > 50                                   # it covers the whole curve
            assert np.isclose(y, mean + 3.0).any() and np.isclose(y, mean - 3.0).any()
            assert "norm ±1SD (test norm)" in str(app.query_one("#plot-caption").render())
            assert BAND_GLYPH in screen_text(app)
            await pilot.press("n")
            await pilot.pause()
            assert not any(mk == BAND_GLYPH for _, _, mk in drawn(plot))

    run(go())


def test_default_normative_is_loaded_in_the_worker_and_bands_appear(trials):
    calls = []

    def load():
        calls.append(threading.current_thread().name)
        return _knee_band(5.0)

    async def go():
        app = GaitBrowser(tree_from_results(trials), load_normative=load)
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            np.testing.assert_allclose(plot.curve.normative[1], 5.0)
            assert app.normative.name == "test norm"

    run(go())
    assert len(calls) == 1 and calls[0] != threading.main_thread().name


def test_quitting_does_not_wait_for_a_slow_read(trials, monkeypatch):
    """A results file whose read blocks until released: the app exits while the read still blocks
    (had the exit waited for the worker, the read would have ended first, after its 30 s timeout)."""
    from gaittool.tui import app as app_module

    release, finished = threading.Event(), threading.Event()

    def slow_read(entry):
        release.wait(30.0)
        finished.set()
        return entry.results

    monkeypatch.setattr(app_module, "read_trial", slow_read)

    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            assert [w.name for w in app.workers if w.is_running] == ["load_trials"]
            app.exit()
        return app

    app = run(go())
    assert not finished.is_set() and not any(w.is_running for w in app.workers)
    assert any(t.name == "gaittool-browse-slow_read" and t.daemon for t in threading.enumerate())
    release.set()


def test_a_trial_chosen_on_another_tab_is_drawn_in_full_on_the_curves_tab(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(160, 45)) as pilot:
            await settle(app, pilot)
            await pilot.press("2", "right_square_bracket", "1")     # the curves pane is hidden meanwhile
            await pilot.pause()
            options = app.query_one("#channels")
            prompts = [str(options.get_option_at_index(i).prompt) for i in range(options.option_count)]
            return app.current_key, prompts, screen_text(app)

    key, prompts, screen = run(go())
    assert key == "memory/walk02"
    assert "Knee extensor moment" in prompts and "Knee power (sagittal)" in prompts   # not cut to the hidden width
    assert "Knee flexion (deg)" in screen
