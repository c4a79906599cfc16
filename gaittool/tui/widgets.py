"""Widgets of ``gaittool browse``: the curve plot, the events timeline strip and the help screen.

The plot draws a :class:`gaittool.tui.views.Curve` with plotext: the normative band (mean +- 1 SD)
as shaded cells, each side's mean as a line and its SD as dotted lines, individual cycles on
demand, and each side's mean foot off as a vertical line. Left and right differ by glyph as well
as by colour (:data:`SIDE_STYLES`: braille dots for left, blocks for right; red and green, the
clinical colours), so they read in a monochrome terminal; a second trial under comparison gets
its own glyphs (:data:`COMPARE_STYLES`). The legend is the caption line under the plot
(:func:`legend`), never drawn over the curves.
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
from textual.widgets import OptionList, Static
from textual_plotext import PlotextPlot

from gaittool.tui.views import Curve, SideCurve

#: Side -> (plotext marker of the mean line, glyph the legend shows, colour, SD marker).
SIDE_STYLES = {"L": ("braille", "⣀⠤", "red", "·"), "R": ("hd", "▄▀", "green", ":"), "": ("braille", "⣀⠤", "cyan", "·")}
#: The same for the trial under comparison (drawn without SD lines).
COMPARE_STYLES = {"L": ("•", "•", "magenta", ""), "R": ("+", "+", "blue", ""), "": ("•", "•", "magenta", "")}
SIDE_COLOURS = {side: style[2] for side, style in SIDE_STYLES.items()}
BAND_COLOUR = "gray"
BAND_GLYPH = "░"
#: Points per 1 % column used to shade the normative band (enough to fill every character row).
_BAND_FILL = 24
#: Most points drawn per series over time (a 60 s trial at 150 Hz has 9000): evenly thinned.
MAX_TIME_POINTS = 2000


def legend(curve: Curve | None, compare: Curve | None = None, *, show_normative: bool = True,
           highlight: tuple[str, int] | None = None) -> Text:
    """The caption under the plot: one entry per drawn series with its glyph, then the band."""
    text = Text()
    if curve is None:
        return text
    if curve.note:
        return Text(curve.note, style="italic")
    for trial, styles in ((curve, SIDE_STYLES), (compare, COMPARE_STYLES)):
        if trial is None:
            continue
        if compare is not None:
            text.append(f"{trial.trial}: ", style="bold")
        for s in trial.sides:
            marker, glyph, colour, _ = styles.get(s.side, styles[""])
            name = s.side or s.label
            text.append(glyph, style=f"bold {colour}")
            text.append(f" {name} n={len(s.cycles)}  " if trial.mode == "cycle" else f" {name}  ")
        if compare is not None and trial is curve and compare.note:
            text.append(f"| {compare.trial}: not tracked  ", style="italic")
    if curve.mode == "cycle":
        if curve.normative is not None and show_normative:
            text.append(BAND_GLYPH * 2, style="grey62")
            text.append(f" norm ±1SD ({curve.normative_name})" if curve.normative_name else " norm ±1SD")
        else:
            text.append("no norm" if curve.normative is None else "norm hidden (n)", style="dim")
        if curve.mirrored:
            text.append("  L sign flipped (own side +)", style="dim")
        if highlight is not None:
            side, i = highlight
            s = curve.side(side)
            when = ""
            if s is not None and i < len(s.cycle_times):
                when = f" {s.cycle_times[i][0]:.2f}-{s.cycle_times[i][1]:.2f} s"
            text.append(f"  ● {side} cycle {i + 1}/{len(s.cycles) if s is not None else 0}{when}", style="bold")
    return text


class CurvePlot(PlotextPlot):
    """The channel curve: what it shows is :attr:`curve` (plain data the tests can read).

    Focusable: with the focus, Left/Right step through the cycles (over the gait cycle) or pan
    (over time); the app's ``+``/``-``/``0`` keys zoom a time plot.
    """

    DEFAULT_CSS = """
    CurvePlot { height: 1fr; width: 1fr; min-height: 8; }
    """
    ALLOW_MAXIMIZE = True
    can_focus = True
    BINDINGS = [Binding("left", "app.step(-1)", "Prev cycle / pan", show=False),
                Binding("right", "app.step(1)", "Next cycle / pan", show=False)]

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.curve: Curve | None = None
        self.compare: Curve | None = None
        self.show_cycles = False
        self.show_normative = True
        self.highlight: tuple[str, int] | None = None
        self.window: tuple[float, float] | None = None
        self.message = "select a trial"
        self._drawn_width = -1

    def show(self, curve: Curve | None, *, compare: Curve | None = None, cycles: bool | None = None,
             normative: bool | None = None, highlight: tuple[str, int] | None = None,
             window: tuple[float, float] | None = None, message: str = "") -> None:
        """Plot ``curve`` (None: clear the plot and show ``message``), ``compare`` over it."""
        self.curve = curve
        self.compare = compare if curve is not None and compare is not None and compare.mode == curve.mode else None
        if cycles is not None:
            self.show_cycles = cycles
        if normative is not None:
            self.show_normative = normative
        self.highlight = highlight
        self.window = window
        self.message = message
        self._draw()
        self.refresh()

    def render(self):
        """The plot, or the message (wrapped) when there is no curve to draw. The figure is drawn
        again when the width changed since it was drawn (the title is fitted to the width, and a
        plot drawn on a hidden tab was 0 wide)."""
        if self.curve is None or not self.curve.sides:
            text = self.message or (f"{self.curve.name}: {self.curve.note or 'no data'}" if self.curve is not None
                                    else "no channel")
            return Text(text, style="bold red" if text.startswith("✗") else "italic")
        if self._drawn_width != self.size.width:
            self._draw()
        return super().render()

    def _title(self, curve: Curve) -> str:
        """``"Knee flexion (deg)"``, then what - / + mean (``"Ext / Flex"``) where the width allows
        (plotext leaves out a title wider than the plot)."""
        unit = f" ({curve.unit})" if curve.unit else ""
        title = f"{curve.name}{unit}"
        width = self.size.width - 8
        if curve.ylabel and len(title) + len(curve.ylabel) + 3 <= width:
            title += f"  −{curve.ylabel}+".replace(" / ", "/")
        return title if len(title) <= width else title[:max(width - 1, 1)] + "…"

    def _draw(self) -> None:
        plt = self.plt
        plt.clear_figure()
        self._drawn_width = self.size.width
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
                plt.scatter(xs.tolist(), ys.tolist(), marker=BAND_GLYPH, color=BAND_COLOUR)
        if self.compare is not None:
            for side in self.compare.sides:
                self._draw_side(side, self.compare.x, curve.mode, COMPARE_STYLES, sd=False, foot_off=False)
        for side in curve.sides:
            self._draw_side(side, x, curve.mode, SIDE_STYLES, sd=self.compare is None)
        if curve.mode == "cycle" and self.highlight is not None:
            side, i = self.highlight
            s = curve.side(side)
            if s is not None and i < len(s.cycles) and np.isfinite(s.cycles[i]).any():
                good = np.isfinite(s.cycles[i])
                plt.plot(x[good].tolist(), s.cycles[i][good].tolist(), marker="●",
                         color=SIDE_STYLES.get(side, SIDE_STYLES[""])[2])
        plt.title(self._title(curve))
        if curve.mode == "cycle":
            plt.xlim(0, 100)
            plt.xticks([0, 20, 40, 60, 80, 100])
            plt.xlabel("% gait cycle")
        else:
            if self.window is not None:
                plt.xlim(*self.window)
            plt.xlabel("time (s)")

    def _draw_side(self, side: SideCurve, x: np.ndarray, mode: str, styles: dict, *, sd: bool = True,
                   foot_off: bool = True) -> None:
        plt = self.plt
        marker, _, colour, sd_marker = styles.get(side.side, styles[""])
        y = side.mean
        if mode == "time":
            keep = np.isfinite(y)
            if self.window is not None:
                keep &= (x >= self.window[0]) & (x <= self.window[1])
            idx = np.flatnonzero(keep)
            if len(idx) > MAX_TIME_POINTS:
                idx = idx[np.linspace(0, len(idx) - 1, MAX_TIME_POINTS).astype(int)]
            if len(idx):
                plt.plot(x[idx].tolist(), y[idx].tolist(), marker=marker, color=colour)
            return
        ok = np.isfinite(y)
        if not ok.any():
            return
        if self.show_cycles:
            for row in side.cycles:
                good = np.isfinite(row)
                if good.any():
                    plt.plot(x[good].tolist(), row[good].tolist(), marker=sd_marker or marker, color=colour)
        elif sd and sd_marker and np.any(side.sd[ok] > 0):
            for band in (side.mean + side.sd, side.mean - side.sd):
                plt.plot(x[ok].tolist(), band[ok].tolist(), marker=sd_marker, color=colour)
        plt.plot(x[ok].tolist(), y[ok].tolist(), marker=marker, color=colour)
        if foot_off and math.isfinite(side.foot_off_pct):
            plt.vline(side.foot_off_pct, colour)


class ChannelList(OptionList):
    """The channel list: Up/Down choose the channel (the plot follows), Left/Right step through
    the cycles of the plotted channel (or pan a time plot)."""

    BINDINGS = [Binding("left", "app.step(-1)", "Prev cycle", show=False),
                Binding("right", "app.step(1)", "Next cycle", show=False)]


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
    ("Tab / Shift+Tab", "pane: trials > channels > plot"),
    ("Up / Down", "previous / next channel (or trial, row)"),
    ("Left / Right", "step through the cycles; pan a time plot"),
    ("[ / ]", "previous / next trial"),
    ("/", "filter channels by name; Esc leaves"),
    ("1 2 3 4", "curves / parameters / events / quality"),
    ("x", "compare with this trial (pin / unpin)"),
    ("c", "individual cycles instead of SD lines"),
    ("n", "normative band on / off"),
    ("t", "over time instead of the gait cycle"),
    ("+ / -", "zoom a time plot in / out"),
    ("< / >", "pan a time plot; 0 shows it all"),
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

