"""Matplotlib figures of the report, rendered as vector PDF (TrueType fonts embedded) for placement on
the report pages.

Every function returns a matplotlib Figure of exactly ``width_pt`` x ``height_pt`` points;
:func:`figures_pdf` renders a report's figures into one multi-page PDF (fonts subset once), whose
pages the page builder lays onto the report pages at 1:1 scale. Left and right have
the same colour and line style everywhere (``SIDE_STYLE``): Okabe-Ito vermillion, solid for left and
blue, dashed for right (distinguishable with colour-vision deficiency and in grey print); the
normative band is light grey behind them.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

PERCENT = np.linspace(0.0, 100.0, 101)
#: side -> (colour, line style, label). The same everywhere in the report.
SIDE_STYLE = {"L": ("#D55E00", "-", "Left"), "R": ("#0072B2", "--", "Right"), "": ("#333333", "-", "Both")}
NORM_COLOUR = "#C8C8C8"
_RC = {"pdf.fonttype": 42, "font.family": "DejaVu Sans", "font.size": 6.5, "axes.titlesize": 7,
       "axes.labelsize": 6, "xtick.labelsize": 5.5, "ytick.labelsize": 5.5, "axes.linewidth": 0.5,
       "xtick.major.width": 0.4, "ytick.major.width": 0.4, "xtick.major.size": 2, "ytick.major.size": 2,
       "legend.fontsize": 6, "svg.fonttype": "none"}
PT_PER_IN = 72.0


@dataclass
class CurvePanel:
    """Data of one curve panel.

    ``sides`` maps side -> (mean (101,), sd (101,), cycles (n, 101), n); ``norm`` is (mean, sd)
    or None; ``foot_off`` maps side -> % of the cycle (NaN: not known); ``message`` is shown
    in the axes when there is nothing to draw.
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


def figures_pdf(figures: list[Figure]) -> bytes:
    """All figures as one PDF, one page each (TrueType fonts embedded once, as subsets)."""
    from matplotlib.backends.backend_pdf import PdfPages

    buf = io.BytesIO()
    with matplotlib.rc_context({"pdf.fonttype": 42}):
        with PdfPages(buf, metadata={"Creator": "gaittool", "Producer": "gaittool"}) as pdf:
            for fig in figures:
                pdf.savefig(fig)
    return buf.getvalue()


def _figure(width_pt: float, height_pt: float) -> Figure:
    return Figure(figsize=(width_pt / PT_PER_IN, height_pt / PT_PER_IN))


def _draw_curve(ax, p: CurvePanel) -> None:
    if p.norm is not None:
        m, s = p.norm
        ax.fill_between(PERCENT, m - s, m + s, color=NORM_COLOUR, lw=0, zorder=1)
    drew = False
    for side, (mean, sd, cycles, n) in p.sides.items():
        colour, ls, _ = SIDE_STYLE[side]
        if p.statistic == "cycles":
            for row in cycles:
                ax.plot(PERCENT, row, color=colour, ls=ls, lw=0.5, zorder=3)
        else:
            ax.fill_between(PERCENT, mean - sd, mean + sd, color=colour, alpha=0.18, lw=0, zorder=2)
            ax.plot(PERCENT, mean, color=colour, ls=ls, lw=1.0, zorder=3)
        fo = p.foot_off.get(side, np.nan)
        if np.isfinite(fo):
            ax.axvline(fo, color=colour, ls=ls, lw=0.6, zorder=2)
        drew = True
    ax.set_xlim(0, 100)
    if p.ylim is not None:
        ax.set_ylim(*p.ylim)
    ax.axhline(0.0, color="#000000", lw=0.3, zorder=1.5)
    ax.set_xticks([0, 20, 40, 60, 80, 100])
    ax.set_title(p.title, pad=2)
    label = " ".join(t for t in (p.ylabel, f"({p.unit})" if p.unit else "") if t)
    if label:
        ax.set_ylabel(label, labelpad=1)
    ax.tick_params(pad=1)
    for spine in ("top", "right"):
        ax.spines[spine].set_visible(False)
    if not drew:
        ax.text(0.5, 0.5, p.message or "no data", transform=ax.transAxes, ha="center", va="center",
                fontsize=6, color="#555555")


def curve_grid(panels: list[CurvePanel], *, columns: int, width_pt: float, height_pt: float,
               legend: bool = True, norm_label: str | None = None) -> Figure:
    """A grid of curve panels (x: % gait cycle) with one legend below; returns the Figure."""
    rows = max(1, -(-len(panels) // columns))
    with matplotlib.rc_context(_RC):
        fig = _figure(width_pt, height_pt)
        legend_h = 14.0 if legend else 0.0
        gs = fig.add_gridspec(rows, columns, left=0.07, right=0.99, top=0.97,
                              bottom=(legend_h + 14.0) / height_pt, hspace=0.55, wspace=0.32)
        for i, p in enumerate(panels):
            ax = fig.add_subplot(gs[i // columns, i % columns])
            _draw_curve(ax, p)
            if i // columns == rows - 1 or i + columns >= len(panels):
                ax.set_xlabel("% gait cycle", labelpad=1)
        if legend:
            handles = [Line2D([], [], color=SIDE_STYLE[s][0], ls=SIDE_STYLE[s][1], lw=1.0,
                              label=f"{SIDE_STYLE[s][2]} mean \u00b1 1 SD") for s in ("L", "R")]
            handles += [Line2D([], [], color="#555555", lw=0.6, label="foot off (vertical line)")]
            if norm_label:
                handles.append(Patch(color=NORM_COLOUR, label=norm_label))
            fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False,
                       bbox_to_anchor=(0.5, 0.0), handlelength=2.4)
        return fig


def map_chart(gvs: dict, gps: dict, *, width_pt: float, height_pt: float, variables: tuple, labels: dict,
              norm_gps: float | None = None) -> Figure:
    """Movement Analysis Profile: GVS bars per variable, left and right side by side, plus the GPS."""
    names = list(variables) + ["GPS"]
    with matplotlib.rc_context(_RC):
        fig = _figure(width_pt, height_pt)
        ax = fig.add_axes((0.07, 0.3, 0.91, 0.6))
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
        ax.set_title(f"GPS overall {overall:.1f} deg" if np.isfinite(overall) else "GPS not available", pad=2)
        for spine in ("top", "right"):
            ax.spines[spine].set_visible(False)
        ax.legend(frameon=False, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2)
        return fig


#: marker per event method (shape differs, so methods are told apart without colour).
METHOD_MARKERS = {"plate": "s", "zeni": "o", "velocity": "^", "file": "D"}


def events_timeline(events: list, *, width_pt: float, height_pt: float) -> Figure:
    """Events over time: one row per trial and side; filled symbols foot strike, open foot off; shape = method."""
    with matplotlib.rc_context(_RC):
        fig = _figure(width_pt, height_pt)
        rows = list(dict.fromkeys((trial, side) for trial, side, *_ in events))
        longest = max((len(f"{t} {s}") for t, s in rows), default=4)
        left = min(0.4, (0.62 * _RC["ytick.labelsize"] * longest + 10.0) / width_pt)  # room for the row labels
        ax = fig.add_axes((left, 0.28, 0.98 - left, 0.62))
        ypos = {r: i for i, r in enumerate(rows)}
        methods_seen = []
        for trial, side, label, t, method in events:
            colour = SIDE_STYLE.get(side, SIDE_STYLE[""])[0]
            mk = METHOD_MARKERS.get(method, "x")
            strike = label == "Foot Strike"
            ax.plot([t], [ypos[(trial, side)]], ls="none", marker=mk, ms=3.2, mec=colour,
                    mfc=colour if strike else "white", mew=0.6)
            if method not in methods_seen:
                methods_seen.append(method)
        ax.set_yticks(range(len(rows)), [f"{t} {s}" for t, s in rows])
        ax.set_ylim(-0.6, len(rows) - 0.4)
        ax.set_xlabel("time (s)", labelpad=1)
        for spine in ("top", "right"):
            ax.spines[spine].set_visible(False)
        if not events:
            ax.text(0.5, 0.5, "no events", transform=ax.transAxes, ha="center", va="center")
        handles = [Line2D([], [], ls="none", marker=METHOD_MARKERS.get(m, "x"), color="#333333", ms=3.5,
                          label=m or "unknown") for m in methods_seen]
        handles += [Line2D([], [], ls="none", marker="o", color="#333333", mfc="#333333", ms=3.5, label="foot strike"),
                    Line2D([], [], ls="none", marker="o", color="#333333", mfc="white", ms=3.5, label="foot off")]
        fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False, bbox_to_anchor=(0.5, 0.0))
        return fig


def residual_bars(residuals: dict, *, width_pt: float, height_pt: float) -> Figure:
    """Mean marker residual per marker (mm), sorted by name."""
    with matplotlib.rc_context(_RC):
        fig = _figure(width_pt, height_pt)
        ax = fig.add_axes((0.07, 0.3, 0.91, 0.62))
        names = sorted(residuals)
        if names:
            ax.bar(np.arange(len(names)), [residuals[n] for n in names], color="#555555", width=0.7)
            ax.set_xticks(np.arange(len(names)), names, rotation=90)
            ax.set_xlim(-0.6, len(names) - 0.4)
        else:
            ax.text(0.5, 0.5, "no marker residuals in the results", transform=ax.transAxes, ha="center", va="center")
            ax.set_xticks([])
        ax.set_ylabel("mean (mm)")
        for spine in ("top", "right"):
            ax.spines[spine].set_visible(False)
        return fig
