"""Report templates: TOML files that list the pages of a report and, per page, its tables and plot panels.

The format is documented in ``docs/report.md``. Templates live in the top-level ``templates/``
folder (``clinical.toml``, ``summary.toml``); :func:`load_template` accepts a name from there or a
path. Panels name a channel by base name and kind (``channel = "KneeFlex"``, ``kind = "angle"``),
never by results label, so templates stay readable; the report resolves the base name per side.
Every key and channel is checked on load: an unknown one is an InputError naming it.
"""
from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass
from pathlib import Path

from gaittool.dofs import DOF_NAMES
from gaittool.errors import InputError

def _template_dir() -> Path:
    """The top-level ``templates/`` of a source checkout (editable install), else the copy that
    ``pip install .`` puts in ``<prefix>/share/gaittool/templates`` (pyproject data-files)."""
    import sys
    import sysconfig
    here = Path(__file__).resolve().parents[2] / "templates"   # gaittool/report/template.py -> repo/templates
    if here.is_dir():
        return here
    for base in (sys.prefix, sysconfig.get_config_var("userbase") or ""):
        candidate = Path(base) / "share" / "gaittool" / "templates"
        if candidate.is_dir():
            return candidate
    return here


#: Folder of the bundled templates (a source checkout or editable install, else the installed copy).
TEMPLATE_DIR = _template_dir()

#: The 43 gait2392 leg muscles (without side suffix): the base names of activation/force channels.
GAIT2392_MUSCLES: tuple[str, ...] = (
    "add_brev", "add_long", "add_mag1", "add_mag2", "add_mag3", "bifemlh", "bifemsh", "ext_dig",
    "ext_hal", "flex_dig", "flex_hal", "lat_gas", "med_gas", "glut_max1", "glut_max2", "glut_max3",
    "glut_med1", "glut_med2", "glut_med3", "glut_min1", "glut_min2", "glut_min3", "grac", "iliacus",
    "psoas", "pect", "per_brev", "per_long", "per_tert", "peri", "quad_fem", "gem", "rect_fem", "sar",
    "semimem", "semiten", "soleus", "tfl", "tib_ant", "tib_post", "vas_int", "vas_lat", "vas_med",
)
_ROTATIONAL = tuple(dict.fromkeys(n[1:] if n[0] in "LR" and n[1].isupper() else n for n in DOF_NAMES[3:]))
_JOINTS = tuple(n for n in _ROTATIONAL if not n.startswith("Pelvic"))
#: Valid base names per panel kind.
CHANNELS: dict[str, tuple[str, ...]] = {
    "angle": _ROTATIONAL + ("FootProgress",),
    "moment": _JOINTS,
    "power": _JOINTS,
    "activation": GAIT2392_MUSCLES,
    "force": GAIT2392_MUSCLES,
    "grf": ("Vertical", "AnteriorPosterior", "MedioLateral"),
}
#: Default plot unit per kind (channels carry their own unit; this is used when a channel is absent).
KIND_UNITS = {"angle": "deg", "moment": "Nm/kg", "power": "W/kg", "activation": "", "force": "N", "grf": "%BW"}

TABLES = ("patient", "session", "model", "normative", "spatiotemporal", "stability", "indices", "quality",
          "excluded_cycles", "events")
SPECIAL_PANELS = ("map", "events_timeline", "marker_residuals")
STATISTICS = ("mean_sd", "cycles")
SIDES = ("L", "R")

_TEMPLATE_KEYS = {"name", "title", "description", "page"}
_PAGE_KEYS = {"title", "columns", "tables", "panel", "text", "panel_height_mm", "panels_first"}
_PANEL_KEYS = {"channel", "kind", "title", "sides", "statistic", "ylim", "normative", "units", "ylabel", "type"}


@dataclass(frozen=True)
class Panel:
    """One plot of a page.

    Attributes
    ----------
    type : str
        ``"curve"`` (a channel over the gait cycle) or one of ``SPECIAL_PANELS``.
    channel, kind : str
        Base name and kind of the channel (curve panels), e.g. ``"KneeFlex"``, ``"angle"``.
    title : str
    sides : tuple[str, ...]
        ``("L", "R")``, ``("L",)`` or ``("R",)``.
    statistic : str
        ``"mean_sd"`` (mean line and +-1 SD band per side) or ``"cycles"`` (every cycle as a thin line).
    ylim : tuple[float, float] or None
    normative : bool
        Draw the normative band (mean +- 1 SD, grey) when normative data are given.
    units : str or None
        Axis unit label; None takes the channel's unit.
    ylabel : str
        Optional text before the unit, e.g. ``"Ext / Flex"`` (negative / positive meaning).
    """

    type: str = "curve"
    channel: str = ""
    kind: str = "angle"
    title: str = ""
    sides: tuple = SIDES
    statistic: str = "mean_sd"
    ylim: tuple | None = None
    normative: bool = True
    units: str | None = None
    ylabel: str = ""


@dataclass(frozen=True)
class Page:
    """One template page: title, tables (in order) then a grid of panels with ``columns`` columns
    (the panels first with ``panels_first``: charts of fixed height above tables that may run on)."""

    title: str
    tables: tuple = ()
    panels: tuple = ()
    columns: int = 3
    text: str = ""
    panel_height_mm: float = 0.0
    panels_first: bool = False


@dataclass(frozen=True)
class Template:
    """A parsed report template."""

    name: str
    title: str
    pages: tuple
    path: str = ""
    description: str = ""


def _unknown(path, where: str, key: str, valid) -> InputError:
    close = difflib.get_close_matches(key, list(valid), n=1)
    hint = f"did you mean '{close[0]}'?" if close else f"valid: {', '.join(sorted(valid))}"
    return InputError(path, f"{where} has unknown key '{key}'", f"remove or rename it ({hint})")


def _parse_panel(raw: dict, path, where: str) -> Panel:
    for key in raw:
        if key not in _PANEL_KEYS:
            raise _unknown(path, where, key, _PANEL_KEYS)
    ptype = raw.get("type", "curve")
    if ptype != "curve" and ptype not in SPECIAL_PANELS:
        raise InputError(path, f"{where} has unknown panel type '{ptype}'",
                         f"use 'curve' or one of {', '.join(SPECIAL_PANELS)}")
    kind = raw.get("kind", "angle")
    channel = raw.get("channel", "")
    if ptype == "curve":
        if kind not in CHANNELS:
            raise InputError(path, f"{where} has unknown kind '{kind}'", f"use one of {', '.join(CHANNELS)}")
        if not channel:
            raise InputError(path, f"{where} has no channel", "add channel = \"KneeFlex\" (a base name)")
        if channel not in CHANNELS[kind]:
            close = difflib.get_close_matches(channel, CHANNELS[kind], n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"valid {kind} channels: {', '.join(CHANNELS[kind])}"
            raise InputError(path, f"{where} has unknown {kind} channel '{channel}'", f"fix the name ({hint})")
    sides = raw.get("sides", list(SIDES))
    if isinstance(sides, str):
        sides = [sides]
    if not sides or any(s not in SIDES for s in sides):
        raise InputError(path, f"{where} has sides {sides!r}", "use [\"L\", \"R\"], [\"L\"] or [\"R\"]")
    statistic = raw.get("statistic", "mean_sd")
    if statistic not in STATISTICS:
        raise InputError(path, f"{where} has unknown statistic '{statistic}'", f"use one of {', '.join(STATISTICS)}")
    ylim = raw.get("ylim")
    if ylim is not None:
        if len(ylim) != 2 or not all(isinstance(v, (int, float)) for v in ylim) or ylim[0] >= ylim[1]:
            raise InputError(path, f"{where} has ylim {ylim!r}", "give [low, high] with low < high")
        ylim = (float(ylim[0]), float(ylim[1]))
    return Panel(type=ptype, channel=channel, kind=kind, title=raw.get("title", channel or ptype),
                 sides=tuple(sides), statistic=statistic, ylim=ylim, normative=bool(raw.get("normative", True)),
                 units=raw.get("units"), ylabel=raw.get("ylabel", ""))


def parse_template(data: dict, *, path: str | Path = "", name: str = "") -> Template:
    """Check and convert a template's TOML data; raise InputError naming the first bad key or channel."""
    for key in data:
        if key not in _TEMPLATE_KEYS:
            raise _unknown(path, "the template", key, _TEMPLATE_KEYS)
    raw_pages = data.get("page")
    if not raw_pages:
        raise InputError(path, "has no [[page]] entries", "add at least one [[page]] with a title")
    pages = []
    for i, rp in enumerate(raw_pages, start=1):
        where = f"page {i}"
        for key in rp:
            if key not in _PAGE_KEYS:
                raise _unknown(path, where, key, _PAGE_KEYS)
        if not rp.get("title"):
            raise InputError(path, f"{where} has no title", "add title = \"...\"")
        where = f"page {i} ('{rp['title']}')"
        tables = tuple(rp.get("tables", ()))
        for t in tables:
            if t not in TABLES:
                raise _unknown(path, f"{where} tables", t, TABLES)
        panels = tuple(_parse_panel(p, path, f"{where} panel {j}") for j, p in enumerate(rp.get("panel", ()), start=1))
        columns = int(rp.get("columns", 3))
        if not 1 <= columns <= 4:
            raise InputError(path, f"{where} has columns = {columns}", "use 1 to 4 columns")
        pages.append(Page(title=rp["title"], tables=tables, panels=panels, columns=columns,
                          text=rp.get("text", ""), panel_height_mm=float(rp.get("panel_height_mm", 0.0)),
                          panels_first=bool(rp.get("panels_first", False))))
    return Template(name=data.get("name", name), title=data.get("title", "Gait analysis report"),
                    pages=tuple(pages), path=str(path), description=data.get("description", ""))


def template_names() -> list[str]:
    """Names of the bundled templates (files in the top-level ``templates/`` folder)."""
    return sorted(p.stem for p in TEMPLATE_DIR.glob("*.toml")) if TEMPLATE_DIR.is_dir() else []


def load_template(name_or_path: str | Path | Template = "clinical") -> Template:
    """Load a template by bundled name (``"clinical"``, ``"summary"``) or by path to a TOML file."""
    if isinstance(name_or_path, Template):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith(".toml") or path.is_file()):
        path = TEMPLATE_DIR / f"{text}.toml"
        if not path.is_file():
            names = template_names()
            raise InputError(text, "is neither a template file nor a bundled template name",
                             f"use one of {', '.join(names) or '(none found in ' + str(TEMPLATE_DIR) + ')'} or a path to a .toml file")
    if not path.is_file():
        raise InputError(path, "does not exist", "give the path of a template .toml file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"is not valid TOML ({exc})", "fix the syntax") from None
    return parse_template(data, path=path, name=path.stem)
