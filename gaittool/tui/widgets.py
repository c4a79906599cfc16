"""Widgets of ``gaittool browse``: the curve plot, the events timeline strip and the help screen.

The plot draws a :class:`gaittool.tui.views.Curve` with plotext: the normative band (mean +- 1 SD)
as shaded cells, each side's mean as a line and its SD as dotted lines (left red, right green, the
clinical colours), individual cycles on demand, and each side's mean foot off as a vertical line.
"""
from __future__ import annotations

import math

import numpy as np
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widget import Widget
from textual.widgets import Static
from textual_plotext import PlotextPlot

from gaittool.tui.views import Curve, SideCurve

SIDE_COLOURS = {"L": "red", "R": "green", "": "cyan"}
BAND_COLOUR = "gray"
#: Points per 1 % column used to shade the normative band (enough to fill every character row).
_BAND_FILL = 24


class CurvePlot(PlotextPlot):
    """The channel curve: what it shows is :attr:`curve` (plain data the tests can read)."""

    DEFAULT_CSS = """
    CurvePlot { height: 1fr; width: 1fr; min-height: 8; }
    """
    ALLOW_MAXIMIZE = True

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.curve: Curve | None = None
        self.show_cycles = False
        self.show_normative = True
        self.message = "select a trial"

    def show(self, curve: Curve | None, *, cycles: bool | None = None, normative: bool | None = None,
             message: str = "") -> None:
        """Plot ``curve`` (None: clear the plot and show ``message``)."""
        self.curve = curve
        if cycles is not None:
            self.show_cycles = cycles
        if normative is not None:
            self.show_normative = normative
        self.message = message
        self._draw()
        self.refresh()

    def render(self):
        """The plot, or the message (wrapped) when there is no curve to draw."""
        if self.curve is None or not self.curve.sides:
            text = self.message or (f"{self.curve.name}: no data" if self.curve is not None else "no channel")
            return Text(text, style="bold red" if text.startswith("✗") else "italic")
        return super().render()

    def _draw(self) -> None:
        plt = self.plt
        plt.clear_figure()
        curve = self.curve
        if curve is None or not curve.sides:
            plt.title(self.message or (f"{curve.name}: no data" if curve is not None else "no channel"))
            plt.xlim(0, 100)
            plt.ylim(0, 1)
            plt.xticks([], [])
            plt.yticks([], [])
            return
        x = curve.x
        if curve.mode == "cycle" and self.show_normative and curve.normative is not None:
            mean, sd = curve.normative
            lo, hi = mean - sd, mean + sd
            ok = np.isfinite(lo) & np.isfinite(hi)
            frac = np.linspace(0.0, 1.0, _BAND_FILL)
            xs = np.repeat(x[ok], _BAND_FILL)
            ys = (lo[ok, None] + (hi - lo)[ok, None] * frac[None, :]).ravel()
            if len(xs):
                plt.scatter(xs.tolist(), ys.tolist(), marker="░", color=BAND_COLOUR)
        for side in curve.sides:
            self._draw_side(side, x, curve.mode)
        unit = f" ({curve.unit})" if curve.unit else ""
        plt.title(f"{curve.name}{unit}")
        if curve.mode == "cycle":
            plt.xlim(0, 100)
            plt.xticks([0, 20, 40, 60, 80, 100])
            plt.xlabel("% gait cycle")
        else:
            plt.xlabel("time (s)")

    def _draw_side(self, side: SideCurve, x: np.ndarray, mode: str) -> None:
        plt = self.plt
        colour = SIDE_COLOURS.get(side.side, "cyan")
        ok = np.isfinite(side.mean)
        if not ok.any():
            return
        if mode == "cycle" and self.show_cycles:
            for row in side.cycles:
                good = np.isfinite(row)
                if good.any():
                    plt.plot(x[good].tolist(), row[good].tolist(), marker="dot", color=colour)
        if mode == "cycle" and not self.show_cycles and np.any(side.sd[ok] > 0):
            for y in (side.mean + side.sd, side.mean - side.sd):
                plt.plot(x[ok].tolist(), y[ok].tolist(), marker="dot", color=colour)
        name = side.side or side.label
        plt.plot(x[ok].tolist(), side.mean[ok].tolist(), marker="braille", color=colour,
                 label=f"{name} n={len(side.cycles)}" if mode == "cycle" else name)
        if mode == "cycle" and math.isfinite(side.foot_off_pct):
            plt.vline(side.foot_off_pct, colour)


class EventStrip(Widget):
    """The events of a trial on a time line: one row per side, ``|`` strike, ``^`` off, ``*`` other."""

    DEFAULT_CSS = """
    EventStrip { height: 4; width: 1fr; padding: 0 1; }
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.events: list[tuple[float, str, str, str]] = []

    def set_events(self, events: list[tuple[float, str, str, str]]) -> None:
        """Show (time, side, label, method) rows."""
        self.events = list(events)
        self.refresh()

    @staticmethod
    def glyph(label: str) -> str:
        """``|`` for a foot/heel strike, ``^`` for a foot/toe off, ``*`` for anything else."""
        low = label.lower()
        if "strike" in low or "contact" in low or low in ("hs", "fs", "ic"):
            return "|"
        if "off" in low or low in ("to", "fo"):
            return "^"
        return "*"

    def window(self, width: int) -> tuple[float, float]:
        """(t0, t1) shown at ``width`` cells: every event, or the first ones when they would be
        closer than 3 cells apart on average (a 60 s treadmill trial has ~200 events)."""
        times = sorted(t for t, *_ in self.events if math.isfinite(t))
        if not times:
            return (math.nan, math.nan)
        fit = max((width - 2) // 3, 2)
        return (times[0], times[-1] if len(times) <= fit else times[fit - 1])

    def render_lines_for_width(self, width: int) -> list[str]:
        """The two side rows (``"L ..."``, ``"R ..."``) for a content ``width`` in cells.

        An event at time t goes to column ``int((t - t0) / (t1 - t0) * (w - 1))`` of the w = width - 2
        cells after the side letter, (t0, t1) being :meth:`window`.
        """
        w = max(width - 2, 8)
        t0, t1 = self.window(width)
        if not math.isfinite(t0):
            return []
        span = (t1 - t0) or 1.0
        lines = []
        for side in ("L", "R"):
            row = [" "] * w
            for t, s, label, _ in self.events:
                if s == side and math.isfinite(t) and t0 <= t <= t1:
                    row[min(int((t - t0) / span * (w - 1)), w - 1)] = self.glyph(label)
            lines.append(f"{side} " + "".join(row))
        return lines

    def render(self) -> Text:
        lines = self.render_lines_for_width(self.size.width - 2)
        if not lines:
            return Text("no events in the results file", style="italic")
        t0, t1 = self.window(self.size.width - 2)
        last = max(t for t, *_ in self.events if math.isfinite(t))
        text = Text()
        for line in lines:
            text.append(line[:2], style="bold")
            text.append(line[2:] + "\n", style=SIDE_COLOURS[line[0]])
        w = len(lines[0]) - 2
        start = f"{t0:.2f} s"
        end = f"{t1:.2f} s" + ("" if t1 >= last else f" (of {last:.1f} s: the table lists all)")
        text.append("  " + start + " " * max(w - len(start) - len(end), 1) + end + "\n", style="dim")
        text.append("  | strike  ^ off  * other", style="dim")
        return text


#: (key, what it does) shown by the help screen, in this order.
HELP_KEYS = (
    ("?", "this help (Esc closes it)"),
    ("q / Ctrl+Q", "quit"),
    ("Tab / Shift+Tab", "next / previous pane"),
    ("Up Down Enter", "move in a list or table; Enter plots"),
    ("[ / ]", "previous / next trial"),
    ("/", "filter channels by name; Esc leaves"),
    ("1 2 3 4", "curves / parameters / events / quality"),
    ("c", "individual cycles instead of SD lines"),
    ("n", "normative band on / off"),
    ("t", "over time instead of the gait cycle"),
    ("b", "hide / show the session list"),
    ("m", "maximise the plot (Esc restores)"),
    ("r / R", "PDF report of the session (R: redo all)"),
    ("s / S", "solve the session (S: even if up to date)"),
    ("F5", "re-read the folder"),
    ("Ctrl+P", "command palette (the same by name)"),
    ("mouse", "click trials, channels, tabs, rows"),
)


class HelpScreen(ModalScreen[None]):
    """The keys of the browser."""

    BINDINGS = [Binding("escape,question_mark,q", "dismiss", "close", show=False)]
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll { width: 64; max-width: 100%; height: auto; max-height: 100%;
                                  border: round $accent; background: $surface; padding: 0 1; }
    """

    def compose(self) -> ComposeResult:
        text = Text()
        text.append("gaittool browse: keys\n\n", style="bold")
        for key, what in HELP_KEYS:
            text.append(f"{key:>15}  ", style="bold cyan")
            text.append(what + "\n")
        with VerticalScroll():
            yield Static(text, id="help-text")

