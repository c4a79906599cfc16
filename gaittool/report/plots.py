"""Matplotlib drawings of the report, as vector PDF pages (TrueType fonts embedded) that carry the plots of
the report pages.

Each drawing function draws into a *container*: a matplotlib ``SubFigure`` of exactly ``width_pt`` x
``height_pt`` points that :func:`page_figure` and :func:`slot` cut out of an A4 figure at the place the
page layout reserved for it. :func:`pages_pdf` renders the A4 figures into one multi-page PDF (fonts
subset once); the page builder lays the text pages over them (``pdf.py``). Left and right have the
same colour and line style everywhere (``SIDE_STYLE``): Okabe-Ito vermillion, solid for left and blue,
dashed for right (distinguishable with colour-vision deficiency and in grey print); the normative band
is light grey behind them.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

PERCENT = np.linspace(0.0, 100.0, 101)
#: side -> (colour, line style, label). The same everywhere in the report.
SIDE_STYLE = {"L": ("#D55E00", "-", "Left"), "R": ("#0072B2", "--", "Right"), "": ("#333333", "-", "Both")}
NORM_COLOUR = "#C8C8C8"
_RC = {"pdf.fonttype": 42, "font.family": "DejaVu Sans", "font.size": 6.5, "axes.titlesize": 7,
       "axes.labelsize": 6, "xtick.labelsize": 5.5, "ytick.labelsize": 5.5, "axes.linewidth": 0.5,
       "xtick.major.width": 0.4, "ytick.major.width": 0.4, "xtick.major.size": 2, "ytick.major.size": 2,
       "legend.fontsize": 6, "svg.fonttype": "none", "axes.spines.top": False, "axes.spines.right": False,
       "xtick.major.pad": 1, "ytick.major.pad": 1, "axes.titlepad": 2, "axes.labelpad": 1}
PT_PER_IN = 72.0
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
    """A transparent figure of one report page (``width_pt`` x ``height_pt`` points)."""
    with matplotlib.rc_context(_RC):
        return Figure(figsize=(width_pt / PT_PER_IN, height_pt / PT_PER_IN), facecolor="none")


def slot(fig: Figure, x: float, y: float, width: float, height: float):
    """The part of a page figure whose lower-left corner is (x, y) pt and size width x height pt, as a
    transparent SubFigure whose coordinates run 0..1 over that rectangle."""
    page_w, page_h = fig.bbox.width * PT_PER_IN / fig.dpi, fig.bbox.height * PT_PER_IN / fig.dpi
    cuts_x = [max(x, 1e-3), width, max(page_w - x - width, 1e-3)]
    cuts_y = [max(page_h - y - height, 1e-3), height, max(y, 1e-3)]
    gs = fig.add_gridspec(3, 3, left=0, right=1, bottom=0, top=1, wspace=0, hspace=0,
                          width_ratios=cuts_x, height_ratios=cuts_y)
    return fig.add_subfigure(gs[1, 1], facecolor="none")


def pages_pdf(figures: list[Figure]) -> bytes:
    """All figures as one PDF, one page each (TrueType fonts embedded once, as subsets)."""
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


def _draw_curve(ax, p: CurvePanel) -> None:
    if p.norm is not None:
        m, s = p.norm
        ax.fill_between(PERCENT, m - s, m + s, color=NORM_COLOUR, lw=0, zorder=1)
    for side, (mean, sd, cycles, n) in p.sides.items():
        colour, ls, _ = SIDE_STYLE[side]
        if p.statistic == "cycles":
            ax.plot(PERCENT, np.asarray(cycles).T, color=colour, ls=ls, lw=0.5, zorder=3)
        else:
            ax.fill_between(PERCENT, mean - sd, mean + sd, color=colour, alpha=0.18, lw=0, zorder=2)
            ax.plot(PERCENT, mean, color=colour, ls=ls, lw=1.0, zorder=3)
        fo = p.foot_off.get(side, np.nan)
        if np.isfinite(fo):
            ax.axvline(fo, color=colour, ls=ls, lw=0.6, zorder=2)
    ax.set_xlim(0, 100)
    lim = y_limits(p)
    if lim is not None:
        ax.set_ylim(*lim)
    if p.sides:
        ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.axhline(0.0, color="#000000", lw=0.3, zorder=1.5)
    else:  # nothing drawn: no scale and no zero line that would read as a flat zero curve
        ax.set_yticks([])
    ax.set_xticks([0, 20, 40, 60, 80, 100])
    ax.set_title(p.title, y=1.0)  # a fixed y: matplotlib skips its costly automatic title placement
    label = " ".join(t for t in (p.ylabel, f"({p.unit})" if p.unit else "") if t)
    if label:
        ax.set_ylabel(label)
    if not p.sides:
        ax.text(0.5, 0.5, p.message or "no data", transform=ax.transAxes, ha="center", va="center",
                fontsize=6, color="#555555")


def curve_grid(container, panels: list[CurvePanel], *, columns: int, height_pt: float,
               norm_label: str | None = None) -> None:
    """A grid of curve panels (x: % gait cycle) with one legend below, drawn into ``container``.

    The legend lists the sides that some panel draws, the foot-off line when one is drawn and the
    normative band when ``norm_label`` is given.
    """
    rows = max(1, -(-len(panels) // columns))
    with matplotlib.rc_context(_RC):
        legend_h = 14.0
        gs = container.add_gridspec(rows, columns, left=0.07, right=0.99, top=0.97,
                                    bottom=(legend_h + 14.0) / height_pt, hspace=0.55, wspace=0.32)
        for i, p in enumerate(panels):
            ax = container.add_subplot(gs[i // columns, i % columns])
            _draw_curve(ax, p)
            if i // columns == rows - 1 or i + columns >= len(panels):
                ax.set_xlabel("% gait cycle")
        shown = [s for s in ("L", "R", "") if any(s in p.sides for p in panels)]
        handles = [Line2D([], [], color=SIDE_STYLE[s][0], ls=SIDE_STYLE[s][1], lw=1.0,
                          label=f"{SIDE_STYLE[s][2]} mean \u00b1 1 SD") for s in shown]
        if any(np.isfinite(p.foot_off.get(s, np.nan)) for p in panels for s in p.sides):
            handles.append(Line2D([], [], color="#555555", lw=0.6, label="foot off (vertical line)"))
        if norm_label:
            handles.append(Patch(color=NORM_COLOUR, label=norm_label))
        if handles:
            container.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False,
                             bbox_to_anchor=(0.5, 0.0), handlelength=2.4)


def map_chart(container, gvs: dict, gps: dict, *, variables: tuple, labels: dict,
              norm_gps: float | None = None) -> None:
    """Movement Analysis Profile: GVS bars per variable, left and right side by side, plus the GPS."""
    names = list(variables) + ["GPS"]
    with matplotlib.rc_context(_RC):
        ax = container.add_axes((0.07, 0.3, 0.91, 0.6))
        x = np.arange(len(names))
        for k, side in enumerate(("L", "R")):
            colour, ls, lab = SIDE_STYLE[side]
            vals = [gvs.get(side, {}).get(v, np.nan) for v in variables] + [gps.get(side, np.nan)]
            ax.bar(x + (k - 0.5) * 0.38, np.nan_to_num(vals), width=0.36, color=colour,
                   hatch=None if side == "L" else "////", edgecolor="white" if side == "L" else colour,
                   fill=side == "L", lw=0.6, label=lab)
        if norm_gps is not None and np.isfinite(norm_gps):
            ax.axhline(norm_gps, color="#777777", lw=0.6, ls=":")
        ax.set_xticks(x, [labels.get(n, n) for n in names], rotation=30, ha="right")
        ax.set_ylabel("deg")
        overall = gps.get("overall", np.nan)
        ax.set_title(f"GPS overall {overall:.1f} deg" if np.isfinite(overall) else "GPS not available", y=1.0)
        ax.legend(frameon=False, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2)


#: marker per event method (shape differs, so methods are told apart without colour).
METHOD_MARKERS = {"plate": "s", "zeni": "o", "velocity": "^", "file": "D"}


def events_timeline(container, events: list, *, width_pt: float, height_pt: float) -> None:
    """Events over time: one row per trial and side; filled symbols foot strike, open foot off; shape = method."""
    with matplotlib.rc_context(_RC):
        rows = list(dict.fromkeys((trial, side) for trial, side, *_ in events))
        longest = max((len(f"{t} {s}") for t, s in rows), default=4)
        left = min(0.4, (0.62 * _RC["ytick.labelsize"] * longest + 10.0) / width_pt)  # room for the row labels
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
        ax.set_yticks(range(len(rows)), [f"{t} {s}" for t, s in rows])
        ax.set_ylim(-0.6, len(rows) - 0.4)
        ax.set_xlabel("time (s)")
        if not events:
            ax.text(0.5, 0.5, "no events", transform=ax.transAxes, ha="center", va="center")
        handles = [Line2D([], [], ls="none", marker=METHOD_MARKERS.get(m, "x"), color="#333333", ms=3.5,
                          label=m or "unknown") for m in methods_seen]
        handles += [Line2D([], [], ls="none", marker="o", color="#333333", mfc="#333333", ms=3.5, label="foot strike"),
                    Line2D([], [], ls="none", marker="o", color="#333333", mfc="white", ms=3.5, label="foot off")]
        container.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False,
                         bbox_to_anchor=(0.5, 0.0))


#: Colour of the bars of markers whose largest residual is flagged.
FLAG_COLOUR = "#CC0000"


def residual_bars(container, residuals: dict, *, height_pt: float, flagged: frozenset = frozenset()) -> None:
    """Mean marker residual per marker (mm), sorted by name; the bars and names of ``flagged`` markers in red."""
    with matplotlib.rc_context(_RC):
        longest = max((len(n) for n in residuals), default=0)
        bottom = (0.62 * _RC["xtick.labelsize"] * longest + 6.0) / height_pt  # room for the vertical names
        ax = container.add_axes((0.07, bottom, 0.91, 1.0 - 6.0 / height_pt - bottom))
        names = sorted(residuals)
        if names:
            ax.bar(np.arange(len(names)), [residuals[n] for n in names], width=0.7,
                   color=[FLAG_COLOUR if n in flagged else "#555555" for n in names])
            ax.set_xticks(np.arange(len(names)), names, rotation=90)
            for tick, n in zip(ax.get_xticklabels(), names):
                if n in flagged:
                    tick.set_color(FLAG_COLOUR)
            ax.set_xlim(-0.6, len(names) - 0.4)
        else:
            ax.text(0.5, 0.5, "no marker residuals in the results", transform=ax.transAxes, ha="center", va="center")
            ax.set_xticks([])
        ax.set_ylabel("mean (mm)")
