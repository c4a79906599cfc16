"""The PDF report: reportlab lays out the pages a template lists; the plots are matplotlib vector
figures placed on the pages at 1:1 scale as Form XObjects (pypdf). Fonts are DejaVu Sans (shipped with matplotlib),
embedded as TrueType subsets both in the text (reportlab) and in the plots (matplotlib ``pdf.fonttype
42``). Every page has the report title, the patient, the page title and "page i of n".
The file is written atomically.
"""
from __future__ import annotations

import datetime as _dt
import functools
import io
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
from pypdf import PdfReader, PdfWriter
from pypdf.generic import ArrayObject, DecodedStreamObject, DictionaryObject, NameObject
from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.ttfonts import TTFont
from reportlab.pdfgen import canvas as rl_canvas
from reportlab.platypus import (BaseDocTemplate, Flowable, Frame, KeepTogether, PageBreak, PageTemplate,
                                Paragraph, Table, TableStyle)
from reportlab.lib.utils import simpleSplit

from gaittool._version import __version__
from gaittool.errors import InputError
from gaittool.gait.indices import GPS_VARIABLES
from gaittool.gait.normative import G, Normative
from gaittool.gait.normative_import import resolve_normative
from gaittool.io.atomic import atomic_path
from gaittool.io.channel_labels import KINETIC_KINDS
from gaittool.report import content, plots
from gaittool.report.template import KIND_UNITS, Page, Panel, Template, load_template

FONT, FONT_BOLD = plots.TEXT_FONT, "DejaVuSans-Bold"
PAGE_W, PAGE_H = A4
MARGIN = 15 * mm
HEADER_H = 12 * mm
FOOTER_H = 9 * mm
FRAME_W = PAGE_W - 2 * MARGIN
FRAME_H = PAGE_H - 2 * MARGIN - HEADER_H - FOOTER_H
GREY_HEAD = colors.HexColor("#E6E6E6")
#: Smallest height a special panel (MAP, events, residuals) is shrunk to so that it fits on a page.
MIN_SPECIAL_H = 24 * mm
GPS_LABELS = {"PelvicTilt": "Pel tilt", "PelvicObl": "Pel obl", "PelvicRot": "Pel rot", "HipFlex": "Hip flex",
              "HipAbAd": "Hip add", "HipRot": "Hip rot", "KneeFlex": "Knee flex", "AnkleFlex": "Ank dors",
              "FootProgress": "Foot prog", "GPS": "GPS"}


def _register_fonts() -> None:
    if FONT in pdfmetrics.getRegisteredFontNames():
        return
    ttf = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    pdfmetrics.registerFont(TTFont(FONT, str(ttf / "DejaVuSans.ttf")))
    pdfmetrics.registerFont(TTFont(FONT_BOLD, str(ttf / "DejaVuSans-Bold.ttf")))
    pdfmetrics.registerFontFamily(FONT, normal=FONT, bold=FONT_BOLD, italic=FONT, boldItalic=FONT_BOLD)


def _styles() -> dict[str, ParagraphStyle]:
    base = ParagraphStyle("body", fontName=FONT, fontSize=8.5, leading=11)
    return {
        "body": base,
        "small": ParagraphStyle("small", parent=base, fontSize=7, leading=9),
        "cell": ParagraphStyle("cell", parent=base, fontSize=7.5, leading=9),
        "h1": ParagraphStyle("h1", parent=base, fontName=FONT_BOLD, fontSize=14, leading=18, spaceAfter=4),
        "h2": ParagraphStyle("h2", parent=base, fontName=FONT_BOLD, fontSize=9.5, leading=12, spaceBefore=6,
                             spaceAfter=3, keepWithNext=1),
        "note": ParagraphStyle("note", parent=base, fontSize=7.5, leading=9.5, textColor=colors.HexColor("#444444")),
    }


def _esc(text) -> str:
    return str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


# --------------------------------------------------------------------------- flowables

class _PagePlots:
    """The A4 matplotlib figures that carry the plots of the report pages, by page number, and the
    rectangle of every plot axes (``layout``: page index, title, (x0, y0, x1, y1) pt)."""

    def __init__(self):
        self.figures: dict[int, object] = {}
        self.layout: list = []

    def draw(self, canvas, draw, x: float, y: float, width: float, height: float) -> None:
        """Draw a plot into its page's figure at (x, y) and its texts on the reportlab ``canvas``."""
        page_no = canvas.getPageNumber()
        fig = self.figures.get(page_no)
        if fig is None:
            fig = self.figures[page_no] = plots.page_figure(PAGE_W, PAGE_H)
        sub = plots.slot(fig, x, y, width, height)
        items = draw(sub) or ()
        _draw_overlay(canvas, items)
        self.layout.extend((page_no - 1, it.title, tuple(float(v) for v in it.rect))
                           for it in items if isinstance(it, plots.Area))


def _draw_overlay(canv, items) -> None:
    """Draw a plot's texts, tick marks, axis lines and legend samples (``plots.Text``, ``Segment``,
    ``Swatch``; page points) with reportlab (``plots.Area`` items are not drawn).

    The stroke and fill colour, line width and dash of tick marks and legend samples are set only where
    they change (a plot has some hundred tick marks in one state). Each text is drawn in a saved state
    translated to its anchor, as before: placed at its point directly instead, MuPDF puts some glyphs
    a third of a pixel elsewhere (at 144 dpi)."""
    canv.saveState()
    state: dict = {}

    def put(key, value, setter):
        if state.get(key, _UNSET) != value:
            setter(_colour(value) if key in ("stroke", "fill") else value)
            state[key] = value

    for it in items:
        if isinstance(it, plots.Area):
            continue
        if isinstance(it, plots.Segment):
            put("stroke", "#000000", canv.setStrokeColor)
            put("lw", it.lw, canv.setLineWidth)
            put("dash", (), canv.setDash)
            canv.line(it.x0, it.y0, it.x1, it.y1)
            continue
        if isinstance(it, plots.Text):
            dy = {"bottom": 0.2, "center": -0.35, "top": -0.8}[it.valign] * it.size
            draw = {"start": canv.drawString, "middle": canv.drawCentredString, "end": canv.drawRightString}[it.align]
            canv.saveState()
            canv.translate(it.x, it.y)
            if it.angle:
                canv.rotate(it.angle)
            canv.setFont(FONT, it.size)
            canv.setFillColor(_colour(it.colour))
            draw(0, dy, it.text)
            canv.restoreState()
            continue
        put("stroke", it.colour, canv.setStrokeColor)
        put("fill", it.colour, canv.setFillColor)
        put("lw", it.lw if it.kind == "line" else 0.6, canv.setLineWidth)
        put("dash", (3.7, 1.6) if it.dashed else (), lambda dash: canv.setDash(list(dash)))
        if it.kind == "line":
            canv.line(it.x, it.y, it.x + it.width, it.y)
        elif it.kind == "patch":
            canv.rect(it.x, it.y - 3.0, it.width, 6.0, stroke=0 if it.filled else 1, fill=1 if it.filled else 0)
        else:
            r, cx = 1.8, it.x + 0.5 * it.width
            fill = 1 if it.filled else 0
            if it.marker == "o":
                canv.circle(cx, it.y, r, stroke=1, fill=fill)
            elif it.marker == "s":
                canv.rect(cx - r, it.y - r, 2 * r, 2 * r, stroke=1, fill=fill)
            else:
                pts = ([(cx, it.y + r), (cx + r, it.y - r), (cx - r, it.y - r)] if it.marker == "^" else
                       [(cx, it.y + r), (cx + r, it.y), (cx, it.y - r), (cx - r, it.y)])
                path = canv.beginPath()
                path.moveTo(*pts[0])
                for pt in pts[1:]:
                    path.lineTo(*pt)
                path.close()
                canv.drawPath(path, stroke=1, fill=fill)
    canv.restoreState()


_UNSET = object()


@functools.lru_cache(maxsize=None)
def _colour(hex_colour: str):
    """The reportlab colour of ``#RRGGBB`` (parsed once per colour)."""
    return colors.HexColor(hex_colour)


class _FigureSlot(Flowable):
    """Reserved space for a plot. Where it is laid out, ``draw(container)`` draws the plot into a matplotlib
    SubFigure of the slot's size on the page's figure (``plots.py``) and returns the plot's texts, which are
    drawn here on the page with reportlab."""

    def __init__(self, draw, width: float, height: float, page_plots: _PagePlots):
        super().__init__()
        self.draw_plot, self.width, self.height, self._plots = draw, width, height, page_plots

    def wrap(self, aw, ah):
        return self.width, self.height

    def drawOn(self, canvas, x, y, _sW=0):
        self._plots.draw(canvas, self.draw_plot, x, y, self.width, self.height)
        super().drawOn(canvas, x, y, _sW)

    def draw(self):
        pass


class _SectionMark(Flowable):
    """Zero-size marker: sets the page title that the page header shows from here on."""

    def __init__(self, title: str, state: dict):
        super().__init__()
        self.title, self._state = title, state

    def wrap(self, aw, ah):
        return 0, 0

    def draw(self):
        self._state["title"] = self.title
        self._state["outline"].append((self.title, self.canv.getPageNumber() - 1))


def _numbered_canvas(footer_left: str):
    class NumberedCanvas(rl_canvas.Canvas):
        """Canvas that writes "page i of n" once n is known (reportlab's two-pass recipe)."""

        def __init__(self, *args, **kwargs):
            kwargs["initialFontName"] = FONT  # not reportlab's non-embedded Helvetica
            super().__init__(*args, **kwargs)
            self._saved = []

        def showPage(self):
            self._saved.append(dict(self.__dict__))
            self._startPage()

        def save(self):
            n = len(self._saved)
            for state in self._saved:
                self.__dict__.update(state)
                self.setFont(FONT, 7)
                self.setFillColor(colors.HexColor("#444444"))
                self.drawRightString(PAGE_W - MARGIN, MARGIN - 2, f"page {self._pageNumber} of {n}")
                self.drawString(MARGIN, MARGIN - 2, footer_left)
                super().showPage()
            super().save()

    return NumberedCanvas


# --------------------------------------------------------------------------- tables

def _table(rows: list[list], widths: list[float], styles: dict, *, header: bool = True, extra=()) -> Table:
    cell = styles["cell"]
    data = [[c if isinstance(c, Flowable) else Paragraph(_esc(c) if not isinstance(c, _Raw) else c.text, cell)
             for c in r] for r in rows]
    t = Table(data, colWidths=widths, repeatRows=1 if header else 0, hAlign="LEFT")
    st = [("FONT", (0, 0), (-1, -1), FONT, 7.5), ("VALIGN", (0, 0), (-1, -1), "TOP"),
          ("LINEBELOW", (0, 0), (-1, -1), 0.25, colors.HexColor("#BBBBBB")),
          ("TOPPADDING", (0, 0), (-1, -1), 1.5), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5)]
    if header:
        st += [("BACKGROUND", (0, 0), (-1, 0), GREY_HEAD), ("LINEBELOW", (0, 0), (-1, 0), 0.6, colors.black)]
    t.setStyle(TableStyle(st + list(extra)))
    return t


class _Raw:
    """Paragraph markup that must not be escaped (bold flags)."""

    def __init__(self, text: str):
        self.text = text


#: Readable names of common cover-page keys (others: first letter capitalised, "_" -> " ").
FIELD_LABELS = {"hjc_method": "Hip joint centre method", "hip_method": "Hip joint centre method",
                "folder": "Session folder", "name": "Name", "medial_markers": "Medial markers",
                "filter": "Filter", "cutoff_hz": "Filter cut-off (Hz)", "filter_mode": "Filter mode",
                "birth_date": "Birth date", "id": "ID", "mass": "Body mass", "height": "Height",
                "threshold_n": "Force plate threshold (N)", "use_file_events": "Events from the file",
                "plate_assignment": "Force plate assignment", "muscles": "Muscle forces",
                "methods": "Calibration methods", "warnings": "Calibration warnings"}


def _field_label(key) -> str:
    key = str(key)
    if key in FIELD_LABELS:
        return FIELD_LABELS[key]
    text = key.replace("_", " ")
    return text[:1].upper() + text[1:]


def _kv_rows(d: dict) -> list[list[str]]:
    rows = []
    for k, v in d.items():
        if isinstance(v, bool):
            v = "yes" if v else "no"
        elif isinstance(v, dict):
            v = ", ".join(f"{a}: {b}" for a, b in v.items())
        elif isinstance(v, (list, tuple)):
            v = ", ".join(str(x) for x in v)
        rows.append([_field_label(k), "none" if v is None or str(v).strip() == "" else str(v)])
    return rows


@dataclass(frozen=True)
class ReportSession:
    """What a report prints about its session beside the trials' results (the cover tables).

    Attributes
    ----------
    name, folder : str
        The session folder's name and path (Session table).
    patient : dict
        Patient fields (``name``, ``id``, ``birth_date``, ``diagnosis`` ...); they override the
        results' header (Patient table).
    subject : dict
        ``mass`` kg, ``height`` m, ``sex``: printed under Patient where the patient fields lack them;
        they override the results' sidecar subject.
    session : dict
        Further Session-table fields (``date``, ``examiner`` ...).
    model : dict
        Model and processing fields, added to the results' provenance options; its ``methods``
        (the calibration's) say whether the trunk was tracked (else its panels read "not tracked").
    conflicts : tuple of str
        Subject values on which session.toml and the static trial disagree (Session table).
    """

    name: str = ""
    folder: str = ""
    patient: Mapping = field(default_factory=dict)
    subject: Mapping = field(default_factory=dict)
    session: Mapping = field(default_factory=dict)
    model: Mapping = field(default_factory=dict)
    conflicts: tuple[str, ...] = ()


def _patient_fields(results: list, session: ReportSession) -> dict:
    fields = {}
    for tr in results:
        fields.update(tr.header.get("patient") or {})
    fields.update(session.patient)
    subject = {}
    for tr in results:
        subject.update(tr.sidecar.get("subject") or {})
    subject.update(session.subject)
    for key, unit, decimals in (("mass", "kg", 1), ("height", "m", 2), ("sex", "", None)):
        value = subject.get(key)
        if key in fields or value in (None, ""):
            continue
        if decimals is not None:
            try:
                value = content.format_value(float(value), decimals)
            except (TypeError, ValueError):
                pass
        fields[key] = f"{value} {unit}".strip()
    return fields


def _model_fields(results: list, session: ReportSession) -> dict:
    fields = {}
    for tr in results:
        fields.update(tr.provenance.options)
    fields.update(session.model)
    if "filter" in fields:                      # "6 Hz zero-lag Butterworth (2nd order)" says both
        fields.pop("cutoff_hz", None)
        fields.pop("filter_mode", None)
    if "methods" in fields:                     # "hip: Harrington 2007, ..." says it
        fields.pop("hip_method", None)
        fields.pop("hjc_method", None)
    if "methods" in fields and isinstance(fields["methods"], Mapping):
        fields["methods"] = {_method_part(k): v for k, v in fields["methods"].items()}
    if "assign_plates_by_belt" in fields:
        fields["plate_assignment"] = _plate_assignment(results, bool(fields.pop("assign_plates_by_belt")))
    versions = sorted({tr.provenance.gaittool_version for tr in results} - {""})
    fields["software"] = f"gaittool {__version__}" + (f" (results: {', '.join(versions)})" if versions else "")
    return fields


def _method_part(key: str) -> str:
    """A calibration's body part as a clinician reads it: ``"Rknee"`` -> ``"right knee"``."""
    key = str(key)
    if len(key) > 1 and key[0] in "RL" and key[1:].islower():
        return f"{'right' if key[0] == 'R' else 'left'} {key[1:]}"
    return key


def _plate_assignment(results: list, by_belt: bool) -> str:
    """How this report's plates were given to the feet: by belt on the trials with belt speeds (a
    treadmill), by the feet's markers on the others."""
    on_belts = [any(label.endswith("Belt.Speed") for label in tr.channels) for tr in results]
    if not by_belt or not any(on_belts):
        return "by the feet's markers"
    if all(on_belts):
        return "by belt (treadmill)"
    return "by belt on the treadmill trials, by the feet's markers on the others"


class _Builder:
    """Builds the story (flowables) of a report from a template."""

    def __init__(self, results, session: ReportSession, template: Template, normative: Normative | None):
        self.results, self.session, self.template, self.norm = results, session, template, normative
        self.st = _styles()
        self.plots = _PagePlots()
        self.state = {"title": "", "outline": []}
        self._indices = None

    # ----- content helpers
    def indices(self):
        if self._indices is None and self.norm is not None:
            self._indices = content.gait_indices(self.results, self.norm)
        return self._indices

    def _heading(self, text):
        return Paragraph(_esc(text), self.st["h2"])

    def table_patient(self):
        fields = _patient_fields(self.results, self.session)
        rows = _kv_rows(fields) or [["Patient", "no patient fields in the session or results"]]
        return [self._heading("Patient"), _table(rows, [45 * mm, FRAME_W - 45 * mm], self.st, header=False)]

    def table_session(self):
        fields = {k: getattr(self.session, k) for k in ("name", "folder") if getattr(self.session, k)}
        fields.update(self.session.session)
        fields.setdefault("trials", ", ".join(tr.name for tr in self.results))
        for i, conflict in enumerate(self.session.conflicts, start=1):
            fields[f"conflict {i}"] = conflict
        fields["report date"] = _dt.date.today().isoformat()
        fields["template"] = self.template.name
        counts = content.cycle_counts(self.results)
        fields["gait cycles (L / R)"] = " / ".join(
            f"{counts[s][0]} ({counts[s][1]} kinematics, {counts[s][2]} kinetics valid)" for s in ("L", "R"))
        return [self._heading("Session"), _table(_kv_rows(fields), [45 * mm, FRAME_W - 45 * mm], self.st, header=False)]

    def table_model(self):
        rows = _kv_rows(_model_fields(self.results, self.session))
        return [self._heading("Model and processing options"),
                _table(rows, [45 * mm, FRAME_W - 45 * mm], self.st, header=False)]

    def table_normative(self):
        if self.norm is None:
            return [self._heading("Normative data"),
                    Paragraph("None (--normative none): the plots show no normative bands, the spatio-temporal "
                              "table no normal ranges, and the gait indices (GPS, MAP, GDI) are not computed.",
                              self.st["body"])]
        gdi = ("computed: the set holds individual normal cycles" if self.norm.has_cycles("angle", "KneeFlex") else
               "not computed: it needs a normative set with individual normal cycles "
               "(gaittool normative build); GPS and MAP are computed")
        rows = [["Name", self.norm.name], ["Source", self.norm.source or "not stated"],
                ["Licence", self.norm.licence or "not stated"],
                ["Contents", f"{len(self.norm.curves)} curves, {len(self.norm.parameters)} parameter ranges"],
                ["Gait Deviation Index", gdi]]
        if self.norm.notes:
            rows.append(["Notes", "; ".join(self.norm.notes)])
        return [self._heading("Normative data"), _table(rows, [45 * mm, FRAME_W - 45 * mm], self.st, header=False)]

    def table_spatiotemporal(self):
        from gaittool.gait.stability import STABILITY_PARAMETERS

        return self._parameter_table("Spatio-temporal parameters (mean \u00b1 SD, n cycles or steps)",
                                     lambda name: name not in STABILITY_PARAMETERS,
                                     "The results hold no spatio-temporal parameters.")

    def table_stability(self):
        """Margins of stability at heel strike (Hof 2005) and minimum toe clearance (Winter 1992)."""
        from gaittool.gait.stability import STABILITY_PARAMETERS

        out = self._parameter_table("Stability and foot clearance (mean \u00b1 SD, n cycles)",
                                    lambda name: name in STABILITY_PARAMETERS,
                                    "The results hold no stability measures (solve the trials again).")
        out.append(Paragraph("Margin of stability: distance from the extrapolated centre of mass (Hof et al. 2005) "
                             "to the heel (AP) and lateral border (ML) of the foot striking the ground, positive "
                             "inside; the AP margin is negative in normal walking. Minimum toe clearance: lowest "
                             "forefoot height in mid-swing above its height in stance (Winter 1992).",
                             self.st["note"]))
        return out

    def _parameter_table(self, heading: str, wanted, empty: str):
        params = {k: v for k, v in content.pooled_parameters(self.results).items() if wanted(k)}
        out = [self._heading(heading)]
        if not params:
            return out + [Paragraph(empty, self.st["body"])]
        head = ["Parameter", "Unit", "Left", "Right", "Both sides", "Normal range"]
        rows, flagged = [head], False
        for name, per_side in params.items():
            label, unit, scale, dec = content.parameter_display(name)
            ref = self.norm.parameters.get(name) if self.norm is not None else None
            cells = []
            for side in ("L", "R", ""):
                if side not in per_side:
                    cells.append("")
                    continue
                m, s, n = per_side[side]
                txt = f"{content.format_value(m * scale, dec)} \u00b1 {content.format_value(s * scale, dec)} ({n})"
                if ref is not None and content.outside_range(m, ref.low, ref.high):
                    arrow = "\u2191" if m > ref.high else "\u2193"
                    cells.append(_Raw(f"<b>{_esc(txt)} {arrow}</b>"))
                    flagged = True
                else:
                    cells.append(txt)
            rng = ("" if ref is None else
                   f"{content.format_value(ref.low * scale, dec)} \u2013 {content.format_value(ref.high * scale, dec)}")
            rows.append([label, unit] + cells + [rng])
        out.append(_table(rows, [37 * mm, 19 * mm, 34 * mm, 34 * mm, 32 * mm, FRAME_W - 156 * mm], self.st))
        if self.norm is None:
            out.append(Paragraph("No normative data: normal ranges are not shown.", self.st["note"]))
        elif flagged:
            out.append(Paragraph("Bold with \u2191/\u2193: mean above/below the normal range.", self.st["note"]))
        return out

    def table_indices(self):
        out = [self._heading("Gait indices")]
        ind = self.indices()
        if ind is None:
            return out + [Paragraph("Not computed: GPS, MAP and GDI need normative data (--normative none was given).",
                                    self.st["body"])]
        gps = ind.profile.gps
        rows = [["Index", "Left", "Right", "Overall"],
                ["Gait Profile Score (deg, Baker 2009)"] + [content.format_value(gps[k], 1) for k in ("L", "R", "overall")]]
        if ind.gdi:
            rows.append(["Gait Deviation Index (Schwartz 2008)"] +
                        [f"{content.format_value(ind.gdi[s][0], 1)} \u00b1 {content.format_value(ind.gdi[s][1], 1)}"
                         if s in ind.gdi else "" for s in ("L", "R")] + [""])
        out.append(_table(rows, [70 * mm, 30 * mm, 30 * mm, 30 * mm], self.st))
        notes = []
        if not ind.gdi or ind.gdi_note:
            notes.append(ind.gdi_note)
        if ind.profile.missing:
            notes.append("not scored (no data or no normative curve): " + ", ".join(ind.profile.missing))
        for n in notes:
            out.append(Paragraph(_esc(n), self.st["note"]))
        return out

    def table_quality(self):
        """Quality items: one column per trial (up to 3 trials), else one row per trial and item.
        Values that need checking are bold and red."""
        found = content.quality_rows(self.results)
        out = [self._heading("Quality by trial")]
        if not found:
            return out + [Paragraph("The results hold no quality figures.", self.st["body"])]

        def cell(value, flagged):
            return _Raw(f'<font color="#CC0000"><b>{_esc(value)}</b></font>') if flagged else value

        trials = list(dict.fromkeys(t for t, *_ in found))
        if len(trials) > 3:
            rows = [["Trial", "Item", "Value"]] + [[t, item, cell(v, f)] for t, item, v, f in found]
            return out + [_table(rows, [30 * mm, 60 * mm, FRAME_W - 90 * mm], self.st)]
        items: dict = {}
        for trial, item, value, flagged in found:
            entry = items.setdefault(item, {})
            old_value, old_flag = entry.get(trial, (None, False))
            entry[trial] = (value if old_value is None else f"{old_value}; {value}", flagged or old_flag)
        rows = [["Item"] + trials] + [[item] + [cell(*vals[t]) if t in vals else "" for t in trials]
                                      for item, vals in items.items()]
        w = (FRAME_W - 52 * mm) / len(trials)
        return out + [_table(rows, [52 * mm] + [w] * len(trials), self.st)]

    def table_excluded_cycles(self):
        exc = content.excluded_cycles(self.results)
        out = [self._heading("Excluded gait cycles")]
        if not exc:
            return out + [Paragraph("No cycle was excluded.", self.st["body"])]
        rows = [["Trial", "Side", "Cycle (s)", "Reason"]] + [
            [t, s, f"{a:.2f}\u2013{b:.2f}", r] for t, s, a, b, r in exc]
        return out + [_table(rows, [52 * mm, 12 * mm, 25 * mm, FRAME_W - 89 * mm], self.st)]

    def table_events(self):
        ev = content.events(self.results)
        out = [self._heading("Gait events by method")]
        if not ev:
            return out + [Paragraph("The results hold no events.", self.st["body"])]
        counts: dict = {}
        for trial, side, label, _, method in ev:
            counts[(trial, side, label, method)] = counts.get((trial, side, label, method), 0) + 1
        rows = [["Trial", "Side", "Event", "Method", "Count"]] + [[*k, str(v)] for k, v in sorted(counts.items())]
        return out + [_table(rows, [30 * mm, 12 * mm, 30 * mm, 30 * mm, 20 * mm], self.st)]

    # ----- panels
    def _untracked(self) -> set[str]:
        """Base names of the DOFs the calibration did not solve (no trunk markers: the trunk)."""
        methods = self.session.model.get("methods") or {}
        trunk = str(methods.get("trunk", ""))
        return {"TrunkTilt", "TrunkFlex", "TrunkRot"} if trunk.startswith("not tracked") else set()

    def curve_panel(self, p: Panel) -> plots.CurvePanel:
        """A template curve panel's data: the sides with valid cycles, the normative band and the
        message shown when there is nothing to draw ("not tracked" for a DOF that was not solved:
        named so by the calibration, or constant over every cycle of both sides)."""
        found, unit = {}, p.units
        for side in p.sides:
            sc = content.side_curves(self.results, p.kind, p.channel, side)
            if sc is not None:
                found[side] = sc
                unit = unit if unit is not None else sc.unit
        untracked = p.kind == "angle" and (p.channel in self._untracked() or
                                           (found and all(content.is_constant(sc) for sc in found.values())))
        sides = {} if untracked else {s: (sc.mean, sc.sd, sc.cycles, len(sc.cycles)) for s, sc in found.items()}
        norm = None
        if p.normative and self.norm is not None:
            c = self.norm.curve(p.kind, p.channel)
            if c is not None:
                scale = 100.0 / G if p.kind == "grf" and c.unit == "N/kg" else 1.0  # older files: N/kg -> % BW
                norm = (c.mean * scale, c.sd * scale)
        foot_off = {s: content.foot_off_percent(self.results, s) for s in sides}
        counts = ", ".join(f"{s} {sides[s][3]}" for s in sides)
        title = p.title + (f" (n {counts})" if sides else "")
        present = any(content.find_channel(tr, p.kind, p.channel, s) is not None for tr in self.results for s in p.sides)
        if untracked:
            msg = "not tracked (no markers for this segment)"
        elif not present:
            msg = "not computed" if p.kind in ("activation", "force") else f"no {p.kind} data in the results"
        elif p.kind in KINETIC_KINDS:
            msg = "no cycles with valid kinetics"
        else:
            msg = f"no valid {p.kind} cycles"
        return plots.CurvePanel(title=title, ylabel=p.ylabel, unit=KIND_UNITS[p.kind] if unit is None else unit,
                                sides=sides, norm=norm if sides else None, foot_off=foot_off, ylim=p.ylim,
                                statistic=p.statistic, message=msg)

    def special_panel(self, p: Panel, width: float, height: float):
        """A drawing function for a special panel, or None when it cannot be drawn (MAP without normative data)."""
        if p.type == "map":
            ind = self.indices()
            if ind is None:
                return None
            return lambda c: plots.map_chart(c, ind.profile.gvs, ind.profile.gps, variables=GPS_VARIABLES,
                                             labels=GPS_LABELS)
        if p.type == "events_timeline":
            ev = content.events(self.results)
            return lambda c: plots.events_timeline(c, ev, width_pt=width, height_pt=height)
        res = content.marker_residuals(self.results)
        flagged = frozenset(m for m, _, _ in content.flagged_markers(self.results))
        return lambda c: plots.residual_bars(c, res, height_pt=height, flagged=flagged)

    def _curve_notes(self, data, curves) -> list:
        if self.norm is None:
            if any(p.normative for p in curves):
                return [Paragraph("No normative data (--normative none): no normative bands are drawn.",
                                  self.st["note"])]
            return []
        lacking = [d.title.split(" (n")[0] for d, p in zip(data, curves)
                   if p.normative and d.sides and self.norm.curve(p.kind, p.channel) is None
                   and p.kind not in ("activation", "force")]
        if not lacking:
            return []
        return [Paragraph(_esc(f"No normative curve in {self.norm.name} for: {', '.join(lacking)}."), self.st["note"])]

    @staticmethod
    def _height(flowables) -> float:
        """Height the flowables take in the frame (for sizing the plot grid below them)."""
        total = 0.0
        for f in flowables:
            if isinstance(f, PageBreak):
                continue
            total += f.wrap(FRAME_W, FRAME_H)[1] + f.getSpaceBefore() + f.getSpaceAfter()
        return total

    def _special_height(self, page: Page, specials: list, above: list) -> float:
        """Height of each special panel: the page's ``panel_height_mm`` (default 55 mm), shrunk (to no less
        than MIN_SPECIAL_H) so that the panels fit in the room left below ``above`` on its last page,
        rather than leaving one panel alone on an otherwise empty page."""
        h = page.panel_height_mm * mm if page.panel_height_mm else 55 * mm
        if not specials:
            return h
        heading = self._height([self._heading("X")])
        used = self._height(above) % FRAME_H  # approximate: split tables repeat their header row
        free = FRAME_H - used - 12.0
        n = len(specials)
        if n * (h + heading) > free and (free - n * heading) / n >= MIN_SPECIAL_H:
            h = (free - n * heading) / n
        return h

    def page(self, page: Page, first: bool) -> list:
        head = [_SectionMark(page.title, self.state), Paragraph(_esc(page.title), self.st["h1"])]
        if page.text:
            head.append(Paragraph(_esc(page.text), self.st["body"]))
        tables = [f for t in page.tables for f in getattr(self, f"table_{t}")()]
        if not page.panels_first:
            head += tables
        story = ([] if first else [PageBreak()]) + head
        curves = [p for p in page.panels if p.type == "curve"]
        specials = [p for p in page.panels if p.type != "curve"]
        if curves:
            data = [self.curve_panel(p) for p in curves]
            notes = self._curve_notes(data, curves)
            rows = -(-len(curves) // page.columns)
            legend_h = 30.0
            if page.panel_height_mm:
                height = rows * page.panel_height_mm * mm + legend_h
            else:
                free = FRAME_H - self._height(head + notes) - 6.0
                if free < rows * 80.0 + legend_h:  # tables filled the page: the grid goes on the next one
                    free = FRAME_H - 6.0
                row_cap = max(150.0, 0.7 * FRAME_W / page.columns)  # no taller than about 4:3 per panel
                height = min(rows * row_cap + legend_h, free)
            norm_label = None
            if any(d.norm is not None for d in data):
                norm_label = f"normal \u00b1 1 SD ({self.norm.name})"
            columns = page.columns

            def draw(c, data=data, columns=columns, height=height, norm_label=norm_label):
                return plots.curve_grid(c, data, columns=columns, height_pt=height, norm_label=norm_label)

            story += notes + [_FigureSlot(draw, FRAME_W, height, self.plots)]
        h = self._special_height(page, specials, story)
        for p in specials:
            draw = self.special_panel(p, FRAME_W, h)
            if draw is None:
                story += [self._heading(p.title),
                          Paragraph("Not shown: the Movement Analysis Profile needs normative data.", self.st["body"])]
            else:
                story.append(KeepTogether([self._heading(p.title), _FigureSlot(draw, FRAME_W, h, self.plots)]))
        return story + tables if page.panels_first else story


def _assemble(text: PdfReader, figures: dict) -> PdfWriter:
    """The report pages: a page with plots is its A4 matplotlib page (``figures[page number]``) with the
    text page's content stream put before its own (in q/Q) and the text page's resources added (the
    matplotlib pages draw no text, so their names, /A1, /H1, /M0 ..., never meet reportlab's fonts): no
    content stream is parsed or re-encoded (pypdf's ``merge_page`` did both, a third of the report's
    time). The figure is transparent; the text goes first, so extraction reads it first. A page
    without plots is the text page as it is."""
    order = sorted(figures)
    art = PdfReader(io.BytesIO(plots.pages_pdf([figures[k] for k in order]))) if order else None
    index = {page_no: i for i, page_no in enumerate(order)}
    writer = PdfWriter()
    save, restore = (writer._add_object(_stream(data)) for data in (b"q\n", b"\nQ\n"))
    for page_no, page in enumerate(text.pages, start=1):
        if page_no not in index:
            writer.add_page(page)
            continue
        merged = writer.add_page(art.pages[index[page_no]])
        resources = DictionaryObject()
        for key, value in merged["/Resources"].get_object().items():   # shared by matplotlib's pages: a copy
            value = value.get_object()
            resources[key] = DictionaryObject(value) if isinstance(value, DictionaryObject) else value
        for key, value in page["/Resources"].get_object().items():
            value = value.get_object()
            if isinstance(value, DictionaryObject):
                target = resources.setdefault(key, DictionaryObject())
                for name, obj in value.items():
                    target[name] = obj.clone(writer)
            elif key not in resources:
                resources[key] = value.clone(writer)
        merged[NameObject("/Resources")] = resources
        merged[NameObject("/Contents")] = ArrayObject([save, *_streams(page, writer), restore, *_streams(merged)])
    return writer


def _streams(page, writer: PdfWriter | None = None) -> list:
    """References to a page's content streams (copied into ``writer`` when given)."""
    ref = page.raw_get("/Contents")
    refs = list(ref.get_object()) if isinstance(ref.get_object(), ArrayObject) else [ref]
    return [r.clone(writer) for r in refs] if writer is not None else refs


def _stream(data: bytes) -> DecodedStreamObject:
    stream = DecodedStreamObject()
    stream.set_data(data)
    return stream


def write_report(results: list, *, session: ReportSession | None = None, template: str | Path | Template = "clinical",
                 normative: Normative | str | Path | None = None, out_pdf: str | Path,
                 layout: list | None = None) -> Path:
    """Write the PDF report of a session's trials, laid out by ``template``; returns the PDF path.

    Parameters
    ----------
    results : list of :class:`gaittool.data.TrialResults`
        The session's walking trials (cycles and parameters are pooled over them).
    session : ReportSession, optional
        What the cover prints about the session beside the results (patient fields override the
        results' header; model fields add to the results' provenance options).
    template : name, path or Template
        ``"clinical"`` (default), ``"summary"``, or a TOML file (docs/report.md).
    normative : Normative, path, "none" or None
        Normative data: None (default) the set shipped with gaittool
        (:func:`gaittool.gait.normative.load_default`), a Normative, a file (gaittool JSON or any form
        :func:`gaittool.gait.normative_import.import_normative` reads), or ``"none"``: no normative data (the
        report says so and draws no bands).
    out_pdf : path
        Written atomically.
    layout : list, optional
        Receives one ``(page index, axes title, (x0, y0, x1, y1))`` per plot axes, in points from the
        page's lower-left corner (where each plot was drawn; the rendering tests check these areas).
    """
    if not results:
        raise InputError(out_pdf, "has no trial results to report", "solve the session's walking trials first")
    session = session or ReportSession()
    tmpl = load_template(template)
    norm = resolve_normative(normative)
    _register_fonts()
    b = _Builder(list(results), session, tmpl, norm)
    story = []
    for i, page in enumerate(tmpl.pages):
        story += b.page(page, first=i == 0)
    patient = _patient_fields(b.results, session)
    who = " ".join(str(patient[k]) for k in ("name", "id") if patient.get(k)) or "patient not named"

    def on_page_end(canv, doc):
        canv.saveState()
        canv.setFont(FONT_BOLD, 8)
        top = PAGE_H - MARGIN
        canv.drawString(MARGIN, top - 8, tmpl.title)
        canv.setFont(FONT, 8)
        canv.drawRightString(PAGE_W - MARGIN, top - 8, who)
        canv.setFont(FONT, 7)
        canv.setFillColor(colors.HexColor("#444444"))
        title = b.state["title"]
        line = simpleSplit(title, FONT, 7, FRAME_W)[0] if title else ""
        canv.drawString(MARGIN, top - 18, line)
        canv.setStrokeColor(colors.HexColor("#888888"))
        canv.setLineWidth(0.5)
        canv.line(MARGIN, top - HEADER_H + 6, PAGE_W - MARGIN, top - HEADER_H + 6)
        canv.restoreState()

    buf = io.BytesIO()
    doc = BaseDocTemplate(buf, pagesize=A4, leftMargin=MARGIN, rightMargin=MARGIN, topMargin=MARGIN,
                          bottomMargin=MARGIN, title=tmpl.title, author="gaittool", subject=who,
                          creator=f"gaittool {__version__}")
    frame = Frame(MARGIN, MARGIN + FOOTER_H, FRAME_W, FRAME_H, id="body", leftPadding=0, rightPadding=0,
                  topPadding=0, bottomPadding=0)
    doc.addPageTemplates([PageTemplate(id="page", frames=[frame], onPageEnd=on_page_end)])
    footer = f"gaittool {__version__} \u00b7 {_dt.date.today().isoformat()} \u00b7 {', '.join(tr.name for tr in b.results)}"
    doc.build(story, canvasmaker=_numbered_canvas(footer[:110]))

    writer = _assemble(PdfReader(io.BytesIO(buf.getvalue())), b.plots.figures)
    if layout is not None:
        layout.extend(b.plots.layout)
    for title, page_index in b.state["outline"]:
        writer.add_outline_item(title=title, page_number=page_index)
    writer.add_metadata({"/Title": tmpl.title, "/Author": "gaittool", "/Creator": f"gaittool {__version__}"})
    out_pdf = Path(out_pdf)
    with atomic_path(out_pdf, suffix=".pdf") as tmp:
        with open(tmp, "wb") as fh:   # atomic_path gave the file the usual mode, not mkstemp's 0600
            writer.write(fh)
    return out_pdf
