"""Matplotlib drawings of the report, as vector PDF pages that carry the plots of the report pages.

Each drawing function draws into a *container*: a matplotlib ``SubFigure`` of exactly the size of
the slot that the page layout reserved for it, cut out of an A4 figure (:func:`page_figure`,
:func:`slot`; 1 figure unit = 1 pt). Matplotlib draws the lines, bands, bars, symbols and ticks
only; every text of a plot (titles, tick labels, axis labels, legends, messages) is returned as
:class:`Text` and :class:`Swatch` items in page points, which the page builder draws with reportlab
in the report's embedded font (``pdf.py``). Matplotlib's text layout and font embedding were two
thirds of the report's drawing time. :func:`pages_pdf` renders the A4 figures into one multi-page
PDF. Left and right have the same colour and line style everywhere (``SIDE_STYLE``): Okabe-Ito
vermillion, solid for left and blue, dashed for right (distinguishable with colour-vision deficiency
and in grey print); the normative band is light grey behind them.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator, NullLocator
from matplotlib.transforms import Affine2D, Bbox
from reportlab.pdfbase.pdfmetrics import stringWidth

PERCENT = np.linspace(0.0, 100.0, 101)
#: side -> (colour, line style, label). The same everywhere in the report.
SIDE_STYLE = {"L": ("#D55E00", "-", "Left"), "R": ("#0072B2", "--", "Right"), "": ("#333333", "-", "Both")}
NORM_COLOUR = "#C8C8C8"
_RC = {"pdf.fonttype": 42, "axes.linewidth": 0.5, "xtick.major.width": 0.4, "ytick.major.width": 0.4,
       "xtick.major.size": 2, "ytick.major.size": 2, "axes.spines.top": False, "axes.spines.right": False,
       "xtick.labelbottom": False, "ytick.labelleft": False, "axes.facecolor": "none"}
PT_PER_IN = 72.0
#: Text sizes (pt) of titles, axis labels, tick labels and legends.
TITLE_PT, LABEL_PT, TICK_PT, LEGEND_PT = 7.0, 6.0, 5.5, 6.0
#: The font the page builder draws the texts in (registered with reportlab by ``pdf.py``), for text widths;
#: CHAR_EM (em per character) estimates them where it is not registered.
TEXT_FONT = "DejaVuSans"
CHAR_EM = 0.6


@dataclass(frozen=True)
class Text:
    """A text of a plot at (x, y) pt on the page: ``align`` start/middle/end, ``valign`` bottom/center/top,
    rotated by ``angle`` degrees about its anchor."""

    x: float
    y: float
    text: str
    size: float = TICK_PT
    align: str = "middle"
    valign: str = "center"
    angle: float = 0.0
    colour: str = "#000000"


@dataclass(frozen=True)
class Area:
    """The plot area (x0, y0, x1, y1) pt of a panel and its title: not drawn, recorded in the report's layout."""

    rect: tuple
    title: str = ""


@dataclass(frozen=True)
class Segment:
    """A straight line (tick mark) from (x0, y0) to (x1, y1) pt on the page."""

    x0: float
    y0: float
    x1: float
    y1: float
    lw: float = 0.4


@dataclass(frozen=True)
class Swatch:
    """A legend sample at (x, y) pt (left end, vertical centre): a ``line`` (dashed or not), a ``patch``
    (filled, or outlined when not ``filled``) or a ``marker`` (s, o, ^, D; filled or open)."""

    x: float
    y: float
    kind: str
    colour: str
    width: float = 18.0
    dashed: bool = False
    marker: str = ""
    filled: bool = True
    lw: float = 1.0
#: Fraction of the data span added above and below when data leave a panel's default limits.
Y_PAD = 0.05


@dataclass
class CurvePanel:
    """Data of one curve panel.

    ``sides`` maps side -> (mean (101,), sd (101,), cycles (n, 101), n); ``norm`` is (mean, sd)
    or None; ``foot_off`` maps side -> % of the cycle (NaN: not known); ``ylim`` are the clinical
    default limits, widened to the data; ``message`` is shown in the axes when there is nothing to draw.
    """

    title: str
    ylabel: str = ""
    unit: str = ""
    sides: dict = field(default_factory=dict)
    norm: tuple | None = None
    foot_off: dict = field(default_factory=dict)
    ylim: tuple | None = None
    statistic: str = "mean_sd"
    message: str = ""


def page_figure(width_pt: float, height_pt: float) -> Figure:
    """A transparent figure of one report page (``width_pt`` x ``height_pt`` points, 1 unit = 1 pt)."""
    with matplotlib.rc_context(_RC):
        return Figure(figsize=(width_pt / PT_PER_IN, height_pt / PT_PER_IN), dpi=PT_PER_IN, facecolor="none")


def slot(fig: Figure, x: float, y: float, width: float, height: float):
    """The part of a page figure whose lower-left corner is (x, y) pt and size width x height pt, as a
    transparent SubFigure whose coordinates run 0..1 over that rectangle."""
    page_w, page_h = fig.bbox.width, fig.bbox.height
    cuts_x = [max(x, 1e-3), width, max(page_w - x - width, 1e-3)]
    cuts_y = [max(page_h - y - height, 1e-3), height, max(y, 1e-3)]
    gs = fig.add_gridspec(3, 3, left=0, right=1, bottom=0, top=1, wspace=0, hspace=0,
                          width_ratios=cuts_x, height_ratios=cuts_y)
    return fig.add_subfigure(gs[1, 1], facecolor="none")


def pages_pdf(figures: list[Figure]) -> bytes:
    """All figures as one PDF, one page each."""
    from matplotlib.backends.backend_pdf import PdfPages

    buf = io.BytesIO()
    with matplotlib.rc_context(_RC):
        with PdfPages(buf, metadata={"Creator": "gaittool", "Producer": "gaittool"}) as pdf:
            for fig in figures:
                pdf.savefig(fig, facecolor="none")
    return buf.getvalue()


def data_limits(p: CurvePanel) -> tuple[float, float] | None:
    """Lowest and highest value the panel draws (side curves as drawn, normative band), or None."""
    parts = []
    for mean, sd, cycles, _ in p.sides.values():
        parts += [cycles] if p.statistic == "cycles" else [mean - sd, mean + sd]
    if p.norm is not None:
        parts += [p.norm[0] - p.norm[1], p.norm[0] + p.norm[1]]
    values = np.concatenate([np.ravel(a) for a in parts]) if parts else np.empty(0)
    values = values[np.isfinite(values)]
    return (float(values.min()), float(values.max())) if len(values) else None


def y_limits(p: CurvePanel) -> tuple[float, float] | None:
    """The panel's default limits widened, with a margin of ``Y_PAD`` of the span, to hold all its data."""
    data = data_limits(p)
    if p.ylim is None or data is None:
        return p.ylim
    low, high = p.ylim
    pad = Y_PAD * max(data[1] - data[0], high - low)
    if data[0] < low:
        low = data[0] - pad
    if data[1] > high:
        high = data[1] + pad
    return low, high


def _width(text: str, size: float) -> float:
    """Advance width (pt) of ``text`` in TEXT_FONT at ``size``."""
    try:
        return stringWidth(text, TEXT_FONT, size)
    except KeyError:
        return CHAR_EM * size * len(text)


def _tick_labels(values) -> list[str]:
    """Tick labels with the fewest decimals that tell the values apart (minus sign U+2212)."""
    values = np.asarray(values, dtype=float)
    text: list[str] = []
    tol = 1e-9 + 1e-6 * (float(np.ptp(values)) if len(values) else 0.0)
    for decimals in range(4):
        text = [f"{v:.{decimals}f}" for v in values]
        if np.allclose([float(t) for t in text], values, rtol=0, atol=tol):
            break
    return [t.replace("-", "\u2212") if t.lstrip("-0.") else t.lstrip("-") for t in text]


def nice_ticks(low: float, high: float, nbins: int = 5) -> np.ndarray:
    """At most ``nbins`` + 1 round tick values inside [low, high] (matplotlib's MaxNLocator)."""
    ticks = MaxNLocator(nbins=nbins).tick_values(low, high)
    span = high - low
    return ticks[(ticks >= low - 1e-9 * span) & (ticks <= high + 1e-9 * span)]


def axes_texts(ax, *, title: str = "", ylabel: str = "", xlabel: str = "", message: str = "",
               xticks=(), xlabels=None, xangle: float = 0.0, yticks=(), ylabels=None) -> list:
    """The texts, ticks and area of one matplotlib axes (:func:`panel_texts` with its box and data transform)."""
    def to_page(x, y):
        return ax.transData.transform(np.column_stack([x, y]))

    return panel_texts(tuple(ax.bbox.extents), to_page, title=title, ylabel=ylabel, xlabel=xlabel,
                       message=message, xticks=xticks, xlabels=xlabels, xangle=xangle, yticks=yticks,
                       ylabels=ylabels)


def panel_texts(rect: tuple, to_page, *, title: str = "", ylabel: str = "", xlabel: str = "", message: str = "",
                xticks=(), xlabels=None, xangle: float = 0.0, yticks=(), ylabels=None) -> list:
    """The texts and ticks of one plot area ``rect`` = (x0, y0, x1, y1) pt, ``to_page(x, y)`` mapping data
    to page points: title above, tick marks and labels below and left, axis labels, ``message`` in the
    middle, and the :class:`Area` itself (for the report's layout). ``xlabels``/``ylabels`` replace the
    numeric tick labels. Matplotlib draws no ticks (creating its Tick artists was a third of the drawing time)."""
    x0, y0, x1, y1 = rect
    out = [Area(rect, title)]
    if title:
        out.append(Text(0.5 * (x0 + x1), y1 + 2.0, title, TITLE_PT, "middle", "bottom"))
    xticks = np.asarray(xticks, dtype=float)
    xt = _tick_labels(xticks) if xlabels is None else list(xlabels)
    xs = to_page(xticks, np.zeros(len(xticks)))[:, 0] if len(xticks) else xticks
    below = y0 - 3.5
    for x, lab in zip(xs, xt):
        out.append(Segment(float(x), y0, float(x), y0 - 2.0))
        if xangle:
            out.append(Text(float(x), below, lab, TICK_PT, "end", "center", xangle))
        else:
            out.append(Text(float(x), below, lab, TICK_PT, "middle", "top"))
    if xlabel:
        out.append(Text(0.5 * (x0 + x1), below - TICK_PT - 1.5, xlabel, LABEL_PT, "middle", "top"))
    yticks = np.asarray(yticks, dtype=float)
    yt = _tick_labels(yticks) if ylabels is None else list(ylabels)
    ys = to_page(np.zeros(len(yticks)), yticks)[:, 1] if len(yticks) else yticks
    for y, lab in zip(ys, yt):
        out += [Segment(x0, float(y), x0 - 2.0, float(y)), Text(x0 - 3.5, float(y), lab, TICK_PT, "end", "center")]
    if ylabel:
        room = max((_width(t, TICK_PT) for t in yt), default=0.0)
        out.append(Text(x0 - 5.0 - room, 0.5 * (y0 + y1), ylabel, LABEL_PT, "middle", "bottom", 90.0))
    if message:
        out.append(Text(0.5 * (x0 + x1), 0.5 * (y0 + y1), message, LABEL_PT, "middle", "center", 0.0, "#555555"))
    return out


def _no_ticks(ax) -> None:
    ax.xaxis.set_major_locator(NullLocator())
    ax.yaxis.set_major_locator(NullLocator())


def legend(container, entries: list, *, y: float | None = None) -> list:
    """A one-line legend centred at the bottom of ``container``: ``entries`` are (Swatch keyword
    arguments without x and y, label). Returns its Swatch and Text items."""
    bx0, by0, bx1, _ = container.bbox.extents
    y = by0 + 6.0 if y is None else y
    widths = [e[0].get("width", 18.0) + 3.0 + _width(lab, LEGEND_PT) for e in entries for lab in [e[1]]]
    gap = 12.0
    x = 0.5 * (bx0 + bx1) - 0.5 * (sum(widths) + gap * (len(entries) - 1))
    out = []
    for (kw, lab), w in zip(entries, widths):
        sw = Swatch(x=x, y=y, **kw)
        out += [sw, Text(x + sw.width + 3.0, y, lab, LEGEND_PT, "start", "center")]
        x += w + gap
    return out


def _draw_curve(container, rect: tuple, p: CurvePanel) -> tuple:
    """Draw a curve panel's bands and lines as figure artists inside ``rect`` (page pt), clipped to it;
    returns (ylim, to_page). No matplotlib Axes: creating one cost more than drawing its curves."""
    lim = y_limits(p)
    if lim is None:
        lim = data_limits(p) or (-1.0, 1.0)
        if lim[1] <= lim[0]:
            lim = (lim[0] - 1.0, lim[1] + 1.0)
    x0, y0, x1, y1 = rect
    sx, sy = (x1 - x0) / 100.0, (y1 - y0) / (lim[1] - lim[0])
    to_page_t = Affine2D().translate(0.0, -lim[0]).scale(sx, sy).translate(x0, y0)
    clip = Bbox.from_extents(*rect)

    def add(artist, z):
        artist.set_transform(to_page_t)
        artist.set_clip_box(clip)
        artist.set_zorder(z)
        container.add_artist(artist)

    def band(low, high, **kw):
        ok = np.isfinite(low) & np.isfinite(high)
        if ok.sum() > 1:
            pts = np.concatenate([np.column_stack([PERCENT[ok], high[ok]]), np.column_stack([PERCENT[ok], low[ok]])[::-1]])
            return Polygon(pts, closed=True, lw=0, **kw)
        return None

    if p.norm is not None:
        m, s_ = p.norm
        poly = band(m - s_, m + s_, facecolor=NORM_COLOUR)
        if poly is not None:
            add(poly, 1)
    for side, (mean, sd, cycles, n) in p.sides.items():
        colour, ls, _ = SIDE_STYLE[side]
        if p.statistic == "cycles":
            for row in np.asarray(cycles):
                add(Line2D(PERCENT, row, color=colour, ls=ls, lw=0.5), 3)
        else:
            poly = band(mean - sd, mean + sd, facecolor=colour, alpha=0.18)
            if poly is not None:
                add(poly, 2)
            add(Line2D(PERCENT, mean, color=colour, ls=ls, lw=1.0), 3)
        fo = p.foot_off.get(side, np.nan)
        if np.isfinite(fo):
            add(Line2D([fo, fo], list(lim), color=colour, ls=ls, lw=0.6), 2)
    if p.sides and lim[0] <= 0.0 <= lim[1]:  # no zero line without data: it would read as a flat zero curve
        add(Line2D([0.0, 100.0], [0.0, 0.0], color="#000000", lw=0.3), 1.5)

    def to_page(x, y):
        return to_page_t.transform(np.column_stack([x, y]))

    return lim, to_page


def curve_grid(container, panels: list[CurvePanel], *, columns: int, height_pt: float,
               norm_label: str | None = None) -> list:
    """A grid of curve panels (x: % gait cycle) with one legend below, drawn into ``container``;
    returns the texts, ticks, axis lines, areas and legend items.

    The legend lists the sides that some panel draws, the foot-off line when one is drawn and the
    normative band when ``norm_label`` is given.
    """
    rows = max(1, -(-len(panels) // columns))
    out = []
    legend_h = 14.0
    gs = container.add_gridspec(rows, columns, left=0.07, right=0.99, top=0.97,
                                bottom=(legend_h + 14.0) / height_pt, hspace=0.55, wspace=0.32)
    bx0, by0, bx1, by1 = container.bbox.extents
    with matplotlib.rc_context(_RC):
        for i, p in enumerate(panels):
            f = gs[i // columns, i % columns].get_position(container)
            rect = (bx0 + f.x0 * (bx1 - bx0), by0 + f.y0 * (by1 - by0), bx0 + f.x1 * (bx1 - bx0),
                    by0 + f.y1 * (by1 - by0))
            lim, to_page = _draw_curve(container, rect, p)
            last_row = i // columns == rows - 1 or i + columns >= len(panels)
            label = " ".join(t for t in (p.ylabel, f"({p.unit})" if p.unit else "") if t)
            out += [Segment(rect[0], rect[1], rect[0], rect[3], 0.5), Segment(rect[0], rect[1], rect[2], rect[1], 0.5)]
            out += panel_texts(rect, to_page, title=p.title, ylabel=label, xlabel="% gait cycle" if last_row else "",
                               message="" if p.sides else (p.message or "no data"),
                               xticks=(0, 20, 40, 60, 80, 100), yticks=nice_ticks(*lim) if p.sides else ())
    shown = [s for s in ("L", "R", "") if any(s in p.sides for p in panels)]
    entries = [({"kind": "line", "colour": SIDE_STYLE[s][0], "dashed": SIDE_STYLE[s][1] == "--"},
                f"{SIDE_STYLE[s][2]} mean \u00b1 1 SD") for s in shown]
    if any(np.isfinite(p.foot_off.get(s, np.nan)) for p in panels for s in p.sides):
        entries.append(({"kind": "line", "colour": "#555555", "lw": 0.6}, "foot off (vertical line)"))
    if norm_label:
        entries.append(({"kind": "patch", "colour": NORM_COLOUR, "width": 12.0}, norm_label))
    return out + legend(container, entries)


def map_chart(container, gvs: dict, gps: dict, *, variables: tuple, labels: dict,
              norm_gps: float | None = None) -> list:
    """Movement Analysis Profile: GVS bars per variable, left and right side by side, plus the GPS;
    returns the texts and legend items."""
    names = list(variables) + ["GPS"]
    with matplotlib.rc_context(_RC):
        ax = container.add_axes((0.07, 0.3, 0.91, 0.6))
        x = np.arange(len(names))
        for k, side in enumerate(("L", "R")):
            colour, ls, lab = SIDE_STYLE[side]
            vals = [gvs.get(side, {}).get(v, np.nan) for v in variables] + [gps.get(side, np.nan)]
            ax.bar(x + (k - 0.5) * 0.38, np.nan_to_num(vals), width=0.36, color=colour,
                   hatch=None if side == "L" else "////", edgecolor="white" if side == "L" else colour,
                   fill=side == "L", lw=0.6)
        if norm_gps is not None and np.isfinite(norm_gps):
            ax.axhline(norm_gps, color="#777777", lw=0.6, ls=":")
        ax.set_xlim(-0.6, len(names) - 0.4)
        _no_ticks(ax)
    overall = gps.get("overall", np.nan)
    out = axes_texts(ax, title=f"GPS overall {overall:.1f} deg" if np.isfinite(overall) else "GPS not available",
                     ylabel="deg", xticks=x, xlabels=[labels.get(n, n) for n in names], xangle=30.0,
                     yticks=nice_ticks(*ax.get_ylim(), nbins=6))
    _, _, bx1, by1 = ax.bbox.extents
    entries = [({"kind": "patch", "colour": SIDE_STYLE["L"][0], "width": 10.0}, "Left"),
               ({"kind": "patch", "colour": SIDE_STYLE["R"][0], "width": 10.0, "filled": False}, "Right")]
    items = legend(container, entries, y=by1 + 6.0)
    shift = bx1 - max(i.x + _width(i.text, LEGEND_PT) for i in items if isinstance(i, Text))
    return out + [type(i)(**{**i.__dict__, "x": i.x + shift}) for i in items]  # right-aligned above the axes


#: marker per event method (shape differs, so methods are told apart without colour).
METHOD_MARKERS = {"plate": "s", "zeni": "o", "velocity": "^", "file": "D"}


def events_timeline(container, events: list, *, width_pt: float, height_pt: float) -> list:
    """Events over time: one row per trial and side; filled symbols foot strike, open foot off; shape = method.
    Returns the texts and legend items."""
    with matplotlib.rc_context(_RC):
        rows = list(dict.fromkeys((trial, side) for trial, side, *_ in events))
        longest = max((len(f"{t} {s}") for t, s in rows), default=4)
        left = min(0.4, (_width("x" * longest, TICK_PT) + 10.0) / width_pt)  # room for the row labels
        bottom, top = 34.0 / height_pt, 1.0 - 6.0 / height_pt  # room for the time axis and the legend
        ax = container.add_axes((left, bottom, 0.98 - left, top - bottom))
        ypos = {r: i for i, r in enumerate(rows)}
        methods_seen = []
        groups: dict = {}
        for trial, side, label, t, method in events:
            groups.setdefault((side, method, label == "Foot Strike"), []).append((t, ypos[(trial, side)]))
            if method not in methods_seen:
                methods_seen.append(method)
        for (side, method, strike), pts in groups.items():
            colour = SIDE_STYLE.get(side, SIDE_STYLE[""])[0]
            t, y = np.array(pts).T
            ax.plot(t, y, ls="none", marker=METHOD_MARKERS.get(method, "x"), ms=3.2, mec=colour,
                    mfc=colour if strike else "white", mew=0.6)
        ax.set_ylim(-0.6, len(rows) - 0.4)
        _no_ticks(ax)
    out = axes_texts(ax, xlabel="time (s)", xticks=nice_ticks(*ax.get_xlim(), nbins=10) if events else (),
                     yticks=range(len(rows)), ylabels=[f"{t} {s}" for t, s in rows],
                     message="" if events else "no events")
    entries = [({"kind": "marker", "colour": "#333333", "marker": METHOD_MARKERS.get(m, "x"), "width": 5.0},
                m or "unknown") for m in methods_seen]
    entries += [({"kind": "marker", "colour": "#333333", "marker": "o", "width": 5.0}, "foot strike"),
                ({"kind": "marker", "colour": "#333333", "marker": "o", "filled": False, "width": 5.0}, "foot off")]
    return out + legend(container, entries)


#: Colour of the bars and names of markers whose residual is flagged.
FLAG_COLOUR = "#CC0000"


def residual_bars(container, residuals: dict, *, height_pt: float, flagged: frozenset = frozenset()) -> list:
    """Mean marker residual per marker (mm), sorted by name; the bars and names of ``flagged`` markers in red.
    Returns the texts."""
    with matplotlib.rc_context(_RC):
        longest = max((len(n) for n in residuals), default=0)
        bottom = (_width("x" * longest, TICK_PT) + 6.0) / height_pt  # room for the vertical names
        ax = container.add_axes((0.07, bottom, 0.91, 1.0 - 6.0 / height_pt - bottom))
        names = sorted(residuals)
        if names:
            ax.bar(np.arange(len(names)), [residuals[n] for n in names], width=0.7,
                   color=[FLAG_COLOUR if n in flagged else "#555555" for n in names])
            ax.set_xlim(-0.6, len(names) - 0.4)
        _no_ticks(ax)
    out = axes_texts(ax, ylabel="mean (mm)", xticks=np.arange(len(names)), xlabels=names, xangle=90.0,
                     yticks=nice_ticks(*ax.get_ylim(), nbins=4) if names else (),
                     message="" if names else "no marker residuals in the results")
    return [Text(**{**t.__dict__, "colour": FLAG_COLOUR}) if isinstance(t, Text) and t.angle == 90.0 and t.text in flagged else t
            for t in out]
