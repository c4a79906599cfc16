"""The browser driven headless with textual's pilot: what is on screen after each step.

Sync tests wrapping ``asyncio.run`` (no pytest plugin needed). Expectations come from the
fixture arrays (numpy means over their cycles), the fixture's event and cycle lists, and the
reference ranges of the synthetic normative set, never from the app's own helpers.
"""
from __future__ import annotations

import asyncio

import numpy as np
import pytest
from textual.widgets import DataTable, Input, OptionList, TabbedContent, Tree

from gaittool.tui.app import GaitBrowser
from gaittool.tui.sessions import tree_from_results
from gaittool.tui.widgets import CurvePlot, HelpScreen
from tests.tui.synthetic import make_trial


def run(coro):
    return asyncio.run(coro)


async def settle(app, pilot):
    """Let the load worker finish and the messages it posted be handled."""
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


def option_names(app) -> list[str]:
    """The channel list as shown, section headers included."""
    options = app.query_one("#channels", OptionList)
    return [str(options.get_option_at_index(i).prompt) for i in range(options.option_count)]


def table_rows(app, selector: str) -> list[list[str]]:
    table = app.query_one(selector, DataTable)
    return [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]


def plotted_series(plot: CurvePlot) -> list[np.ndarray]:
    """The y data handed to plotext, one array per drawn series."""
    return [np.asarray(y, dtype=float) for y in plot.plt.monitor.y]


def test_open_move_to_trial_and_plot_knee_flexion(trials, normative):
    tree = tree_from_results(trials, session="S01")

    async def go():
        app = GaitBrowser(tree, normative=normative)
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            assert app.current_key == "S01/walk01"
            labels = [str(n.label) for n in app.query_one("#trials", Tree).root.children[0].children]
            assert [lab.strip() for lab in labels] == ["walk01", "walk02"]
            await pilot.press("down")          # the tree has the focus: next trial
            await pilot.pause()
            assert app.current_key == "S01/walk02"
            assert app.sub_title == "S01/walk02"
            await pilot.press("slash", *"knee flex", "enter")
            await pilot.pause()
            plot = app.query_one(CurvePlot)
            ch = trials[1].channels
            assert plot.curve.name == "Knee flexion" and plot.curve.key == "angle:KneeFlex"
            assert plot.curve.labels == ("Rotation LKneeFlex", "Rotation RKneeFlex")
            assert plot.curve.mode == "cycle"
            for side in "LR":
                expect = np.mean(ch[f"Rotation {side}KneeFlex"].cycles, axis=0)
                got = plot.curve.side(side).mean
                np.testing.assert_allclose(got, expect, rtol=0, atol=1e-12)
                np.testing.assert_allclose(got, ch[f"Rotation {side}KneeFlex"].cycles_mean, atol=1e-12)
                # the same mean was handed to plotext (and drawn with the side's colour)
                assert any(len(y) == 101 and np.allclose(y, expect, atol=1e-9) for y in plotted_series(plot))
            assert plot.curve.normative is not None
            np.testing.assert_allclose(plot.curve.normative[1], 4.0)
            # foot off of the valid left cycles: 0.62 of each stride in the fixture
            assert plot.curve.side("L").foot_off_pct == pytest.approx(62.0, abs=1e-9)

    run(go())


def test_individual_cycles_on_demand_and_time_series(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            plot = app.query_one(CurvePlot)
            n_before = len(plot.plt.monitor.y)
            await pilot.press("c")
            await pilot.pause()
            assert plot.show_cycles
            cycles = trials[0].channels["Rotation LKneeFlex"].cycles
            drawn = plotted_series(plot)
            for row in cycles:  # every individual left cycle is drawn
                assert any(len(y) == 101 and np.allclose(y, row) for y in drawn)
            # 2 sides x 5 cycles + 2 means instead of 2 x (mean + 2 SD lines)
            assert len(drawn) == 2 * (len(cycles) + 1) and n_before == 2 * 3
            # a channel without cycles is plotted over time
            await pilot.press("slash", *"walking", "enter")
            await pilot.pause()
            curve = plot.curve
            speed = trials[0].channels["Walking.Speed"]
            assert curve.mode == "time" and curve.labels == ("Walking.Speed",)
            np.testing.assert_allclose(curve.x, np.arange(len(speed.data)) / 100.0)
            np.testing.assert_allclose(curve.sides[0].mean, speed.data)

    run(go())


def test_channel_search_filters_the_list(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=(110, 30)) as pilot:   # wide: names up to 27 characters are not cut
            await settle(app, pilot)
            everything = option_names(app)
            # clinical names in the report's order (templates/clinical.toml), under section headers
            assert everything == ["KINEMATICS", "Hip flexion", "Hip ab/adduction", "Knee flexion",
                                  "Ankle dorsiflexion", "KINETICS", "Knee extensor moment", "POWERS",
                                  "Knee power (sagittal)", "OTHER", "Walking speed"]
            await pilot.press("slash", *"ankle")
            await pilot.pause()
            assert app.query_one("#search", Input).value == "ankle"
            assert option_names(app) == ["KINEMATICS", "Ankle dorsiflexion"]
            await pilot.press("enter")
            await pilot.pause()
            assert app.query_one(CurvePlot).curve.labels == ("Rotation LAnkleFlex", "Rotation RAnkleFlex")
            assert app.focused is app.query_one("#channels")
            await pilot.press("slash", "ctrl+u", *"moment knee")
            await pilot.pause()
            assert option_names(app) == ["KINETICS", "Knee extensor moment"]
            await pilot.press("ctrl+u", *"zzz")
            await pilot.pause()
            assert option_names(app) == []

    run(go())


def test_tables_show_parameters_events_and_quality(trials, normative):
    async def go():
        app = GaitBrowser(tree_from_results(trials), normative=normative)
        async with app.run_test(size=(140, 40)) as pilot:
            await settle(app, pilot)
            await pilot.press("slash", *"knee", "enter", "2")   # from the channel list to the table
            await pilot.pause()
            assert app.query_one(TabbedContent).active == "params"
            assert app.focused is app.query_one("#params-table", DataTable)
            params = {row[0]: row for row in table_rows(app, "#params-table")}   # 120 columns: one row each
            assert params["Step length (m)"][1] == "0.66 ± 0.02 (5)"
            assert params["Step length (m)"][2] == "0.64 ± 0.021 (5)"
            assert params["Step width (m)"][3] == "0.31 ± 0.01 (10)"
            assert params["Step width (m)"][4] == "0.08-0.16" and params["Step width (m)"][5] == "LR↑"
            assert params["Cadence (steps/min)"][5] == ""          # 109.1 is inside 102-118
            await pilot.press("3")
            events = table_rows(app, "#events-table")
            fixture = sorted(trials[0].events, key=lambda e: e.time)
            assert len(events) == len(fixture) == 20
            assert [r[3] for r in events] == [e.method for e in fixture]
            assert events[0] == [f"{fixture[0].time:.3f}", "L", "Foot Strike", "force plate"]
            await pilot.press("4")
            shown = [(k.replace("\n", " "), v.replace("\n", " ")) for k, v in table_rows(app, "#quality-table")]
            quality = dict(shown)
            assert quality["marker RMS residual"] == "mean 4.2 mm, max 9.7 mm"
            assert quality["pelvis residual force"] == "RMS 12.5 N (1.8 % BW), max 40 N"
            assert quality["reserve moments"] == "R max 2.5 N·m (R knee flexion), L max 0.9 N·m (L knee flexion)"
            excluded = [v for k, v in shown if k == "excluded cycle"]
            assert len(excluded) == 2 and "gap in LLM" in excluded[0] and "foot on two plates" in excluded[1]
            cycles = table_rows(app, "#cycles-table")
            assert len(cycles) == 10 and cycles[2][4] == "NO" and cycles[2][6] == "gap in LLM longer than 0.1 s"

    run(go())


def test_help_screen_and_trial_keys(trials):
    async def go():
        app = GaitBrowser(tree_from_results(trials + [make_trial("walk03", seed=3)]))
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot)
            await pilot.press("question_mark")
            await pilot.pause()
            assert isinstance(app.screen, HelpScreen)
            text = str(app.screen.query_one("#help-text").render())
            for key in ("r / R", "[ / ]", "/", "c", "Ctrl+P"):
                assert key in text
            await pilot.press("escape")
            await pilot.pause()
            assert not isinstance(app.screen, HelpScreen)
            await pilot.press("m")          # maximise the plot, Esc restores
            await pilot.pause()
            assert app.screen.maximized is app.query_one(CurvePlot)
            await pilot.press("escape")
            await pilot.pause()
            assert app.screen.maximized is None
            await pilot.press("b")          # hide the session list: the plot gets its columns
            await pilot.pause()
            assert app.query_one("#sidebar").display is False
            await pilot.press("b")
            await pilot.pause()
            titles = [c.title for c in app.get_system_commands(app.screen)]
            assert "Report: produce the PDF for the selected session" in titles
            assert "Solve: (re)run the solve stage for the selected session" in titles
            # mouse: a click on the third tree line (session, walk01, walk02) and on a tab
            await pilot.click("#trials", offset=(6, 2))
            await pilot.pause()
            assert app.current_key == "memory/walk02"
            await pilot.click("#main Tab#--content-tab-quality")
            await pilot.pause()
            assert app.query_one(TabbedContent).active == "quality"
            await pilot.press("1", "left_square_bracket")
            await pilot.pause()
            seen = []
            for key in ("right_square_bracket", "right_square_bracket", "right_square_bracket",
                        "left_square_bracket"):
                await pilot.press(key)
                await pilot.pause()
                seen.append(app.current_key.split("/")[1])
            return seen

    assert run(go()) == ["walk02", "walk03", "walk01", "walk03"]


def test_layout_adapts_to_the_terminal(trials):
    async def go(size):
        app = GaitBrowser(tree_from_results(trials))
        async with app.run_test(size=size) as pilot:
            await settle(app, pilot)
            return (app.screen.has_class("-narrow"), app.query_one("#sidebar").outer_size.width,
                    app.query_one(CurvePlot).size)

    narrow, side80, plot80 = run(go((80, 24)))
    wide, side160, plot160 = run(go((160, 50)))
    assert narrow and not wide
    assert side80 == 20 and side160 == 32
    assert plot80.width >= 30 and plot80.height >= 12          # readable at 80x24
    assert plot160.width > plot80.width and plot160.height > plot80.height
