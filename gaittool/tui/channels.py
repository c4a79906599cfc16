"""The channel list of ``gaittool browse``: clinical names, grouped as the report groups them.

A results file stores each side as its own channel (``"Rotation LKneeFlex"``,
``"Rotation RKneeFlex"``); the browser plots both sides of one quantity together, so it groups
them under one clinical name (``"Knee flexion"``, the report's panel title from
``templates/clinical.toml``) and one key (``"angle:KneeFlex"``, the same in every trial, so the
plotted quantity stays put when the trial or the comparison changes). Groups are listed by
section, as the report's pages are: kinematics, kinetics (moments), powers, ground reaction
forces, muscle activations, muscle forces, then everything else (pelvis position, residuals,
reserves, belt speed, plates).

A DOF the subject model did not solve (the trunk without trunk markers) is *not tracked*: its
channels hold the static pose, not data, and the list says so (:func:`untracked_dofs`).
"""
from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from gaittool.data import Channel, TrialResults
from gaittool.io.channel_labels import dof_of

_TOKEN = re.compile(r"[^ .]+")

#: (section id, title) in list order; the first five are the report's pages (templates/clinical.toml).
SECTIONS = (("kinematics", "Kinematics"), ("kinetics", "Kinetics"), ("powers", "Powers"),
            ("grf", "Ground reaction forces"), ("activations", "Muscle activations"),
            ("forces", "Muscle forces"), ("other", "Other"))
_SECTION_OF_KIND = {"angle": "kinematics", "moment": "kinetics", "power": "powers", "grf": "grf",
                    "activation": "activations", "force": "forces"}

#: Side-less DOFs whose left cycles are shown with the sign flipped, as the report and the normative
#: data show them ("own side up / forward +"): the same set as ``gaittool.gait.normative.MIRRORED_ON_LEFT``
#: (kept here because importing gait/ costs ~1 s at start; a test checks that the two are equal).
MIRRORED_ON_LEFT = frozenset({"PelvicObl", "PelvicRot", "TrunkFlex", "TrunkRot"})

#: gait2392 muscle abbreviations (OpenSim) -> anatomical names, for muscles the report template does not title.
MUSCLE_NAMES = {
    "add_brev": "Adductor brevis", "add_long": "Adductor longus", "add_mag": "Adductor magnus",
    "bifemlh": "Biceps femoris (long head)", "bifemsh": "Biceps femoris (short head)",
    "ext_dig": "Extensor digitorum longus", "ext_hal": "Extensor hallucis longus",
    "flex_dig": "Flexor digitorum longus", "flex_hal": "Flexor hallucis longus",
    "lat_gas": "Gastrocnemius lateralis", "med_gas": "Gastrocnemius medialis", "glut_max": "Gluteus maximus",
    "glut_med": "Gluteus medius", "glut_min": "Gluteus minimus", "grac": "Gracilis", "iliacus": "Iliacus",
    "psoas": "Psoas", "pect": "Pectineus", "per_brev": "Peroneus brevis", "per_long": "Peroneus longus",
    "per_tert": "Peroneus tertius", "peri": "Piriformis", "quad_fem": "Quadratus femoris", "gem": "Gemelli",
    "rect_fem": "Rectus femoris", "sar": "Sartorius", "semimem": "Semimembranosus", "semiten": "Semitendinosus",
    "soleus": "Soleus", "tfl": "Tensor fasciae latae", "tib_ant": "Tibialis anterior",
    "tib_post": "Tibialis posterior", "vas_int": "Vastus intermedius", "vas_lat": "Vastus lateralis",
    "vas_med": "Vastus medialis",
}
#: Axis words of the canonical lab frame (docs/conventions.md: X progression, Y left, Z up).
AXIS_WORDS = {"X": "anterior-posterior", "Y": "medio-lateral", "Z": "vertical"}
#: Clinical names of the rotational DOFs where the template is unavailable (same words as its titles).
DOF_TITLES = {
    "PelvicTilt": "Pelvic tilt", "PelvicObl": "Pelvic obliquity", "PelvicRot": "Pelvic rotation",
    "TrunkTilt": "Trunk tilt", "TrunkFlex": "Trunk lateral lean", "TrunkRot": "Trunk rotation",
    "HipFlex": "Hip flexion", "HipAbAd": "Hip ab/adduction", "HipRot": "Hip rotation", "KneeFlex": "Knee flexion",
    "AnkleFlex": "Ankle dorsiflexion", "AnklePron": "Subtalar pronation", "FootProgress": "Foot progression",
}
#: Leading word of a results label -> what it is (channels outside the report's sections).
_QUANTITY_WORDS = {"Position": "position", "Reserve": "reserve moment", "Residual": "residual"}


@dataclass(frozen=True)
class ChannelGroup:
    """One quantity with its per-side channels.

    Attributes
    ----------
    key : str
        Stable id across trials: ``"angle:KneeFlex"``, ``"grf:Z"``, or the label without its side.
    name : str
        Clinical name (``"Knee flexion"``).
    section : str
        One of the :data:`SECTIONS` ids.
    labels : dict[str, str]
        Side (``"L"``, ``"R"``, ``""``) -> channel label, left first.
    unit, kind : str
    ylabel : str
        What negative / positive mean (``"Ext / Flex"``), from the template; may be "".
    tracked : bool
        False for a DOF the model did not solve: the channels hold no data.
    mirror_left : bool
        The left cycles are shown with the sign flipped (:data:`MIRRORED_ON_LEFT`).
    """

    key: str
    name: str
    section: str = "other"
    labels: dict = field(default_factory=dict)
    unit: str = ""
    kind: str = "other"
    ylabel: str = ""
    tracked: bool = True
    mirror_left: bool = False

    def has_cycles(self, channels: Mapping[str, Channel]) -> bool:
        """Whether any side has time-normalised cycles to plot over the gait cycle."""
        return any(channels[label].cycles is not None and len(channels[label].cycles) > 0
                   for label in self.labels.values())

    @property
    def search_text(self) -> str:
        """Lower-case text the filter matches: clinical name, section, labels and kind."""
        return " ".join([self.name, dict(SECTIONS)[self.section], *self.labels.values(), self.kind]).lower()


def strip_side(label: str, side: str) -> str:
    """The label with the side letter removed from the first token that starts with it.

    ``strip_side("Rotation LKneeFlex", "L") == "Rotation KneeFlex"``,
    ``strip_side("L.Step.Length", "L") == "Step.Length"``,
    ``strip_side("Force soleus_r", "R") == "Force soleus"``; a label without such a token is
    returned unchanged (the group then holds only this side).
    """
    if side not in ("L", "R"):
        return label
    for match in _TOKEN.finditer(label):
        token, a, b = match.group(), match.start(), match.end()
        if token == side:
            if b < len(label):  # drop the token and the separator after it
                return label[:a] + label[b + 1:]
            return label[:max(a - 1, 0)]
        if len(token) > 1 and token[0] == side and (token[1].isupper() or token[1].isdigit()):
            return label[:a] + label[a + 1:]
        if len(token) > 2 and token.endswith("_" + side.lower()):  # OpenSim muscle: soleus_r
            return label[:b - 2] + label[b:]
    return label


@functools.lru_cache(maxsize=1)
def report_titles() -> dict[tuple[str, str], tuple[str, str, int]]:
    """(kind, base) -> (title, ylabel, order) of the curve panels of the clinical report template.

    Read once from ``templates/clinical.toml`` (:func:`gaittool.report.template.load_template`);
    an empty dict where the template cannot be read (the names then come from :data:`DOF_TITLES`).
    """
    from gaittool.errors import GaitError
    from gaittool.report.template import load_template

    try:
        template = load_template("clinical")
    except (GaitError, OSError):
        return {}
    titles: dict = {}
    for page in template.pages:
        for panel in page.panels:
            if panel.type == "curve" and panel.title:
                titles.setdefault((panel.kind, panel.channel), (panel.title, panel.ylabel, len(titles)))
    return titles


def _base_of(label: str, channel: Channel) -> tuple[str, str] | None:
    """(kind, base) of a channel of a report section (``("angle", "KneeFlex")``), else None."""
    plain = label[2:] if label[:2] in ("L.", "R.") else label
    if channel.kind in ("angle", "moment", "power"):
        dof = dof_of(plain)
        if dof is not None:
            return channel.kind, dof[1:] if dof[0] in "LR" and dof[1:4] in ("Hip", "Kne", "Ank") else dof
        if plain in ("LProgression", "RProgression"):
            return "angle", "FootProgress"
    quantity, _, rest = plain.partition(" ")
    if quantity in ("Activation", "Force") and rest[-2:] in ("_l", "_r"):
        return quantity.lower(), rest[:-2]
    if channel.kind == "grf" and re.fullmatch(r"[LR]\.GRF\.[XYZ]", label):
        return "grf", label[-1]
    return None


def muscle_name(base: str) -> str:
    """``"glut_med1"`` -> ``"Gluteus medius 1"``, ``"soleus"`` -> ``"Soleus"`` (unknown: the base itself)."""
    stem, number = re.fullmatch(r"(.*?)(\d*)", base).groups()
    name = MUSCLE_NAMES.get(stem, base.replace("_", " ").capitalize())
    return f"{name} {number}" if number and name != base else name


def clinical_name(kind: str, base: str) -> tuple[str, str, int]:
    """(name, ylabel, order) of a report-section quantity; order ranks it within its section.

    The report's panel title where the template has one (``("angle", "KneeFlex")`` -> ``"Knee
    flexion"``); a muscle force takes its activation's title (the section tells them apart), a
    numbered muscle bundle keeps its number (``"Gluteus maximus 2"``); a moment or power without a
    panel is named after its angle (``"Trunk tilt moment"``).
    """
    titles = report_titles()
    if kind in ("activation", "force"):
        title, _, order = titles.get(("activation", base), (muscle_name(base), "", 10_000))
        if base[-1:].isdigit() and not title[-1:].isdigit():
            title = f"{title} {base[-1]}"
        return title, "", order
    if (kind, base) in titles:
        return titles[(kind, base)]
    if kind == "grf":
        return f"GRF {AXIS_WORDS.get(base, base)}", "", "XYZ".find(base)
    angle = titles.get(("angle", base))
    title = angle[0] if angle else DOF_TITLES.get(base, base)
    order = angle[2] if angle else 10_000
    if kind == "angle":
        return title, "", order
    order += 1_000  # after the quantities the report plots
    return f"{title} {'moment' if kind == 'moment' else 'power'}", "", order


def _other_name(name: str) -> str:
    """A readable name for a channel outside the report's sections (``"Position PelvisX"`` ->
    ``"Pelvis position X"``, ``"Residual Pelvis.Force.Z"`` -> ``"Pelvis residual force Z"``)."""
    quantity, _, rest = name.partition(" ")
    if quantity in _QUANTITY_WORDS and rest:
        what = _QUANTITY_WORDS[quantity]
        if quantity == "Position" and rest[-1:] in "XYZ":
            return f"Pelvis position {rest[-1]} ({AXIS_WORDS[rest[-1]]})"
        if quantity == "Reserve":
            dof = dof_of(f"Reserve L{rest}") or dof_of(name)
            base = dof[1:] if dof and dof[0] in "LR" else rest
            return f"{DOF_TITLES.get(base, base)} {what}"
        parts = rest.split(".")
        if parts[0] == "Marker":
            return f"Marker residual {'RMS' if parts[1:] == ['RMS'] else ' '.join(parts[1:])}"
        return f"{parts[0]} {what} {' '.join(p.lower() if len(p) > 1 else p for p in parts[1:])}".strip()
    plate = re.fullmatch(r"FP(\d+)\.(Force|COP|Moment)\.([XYZ])", name)
    if plate:
        what = {"Force": "force", "COP": "centre of pressure", "Moment": "free moment"}[plate.group(2)]
        return f"Plate {plate.group(1)} {what} {plate.group(3)}"
    words = name.replace(".", " ").replace("_", " ").split()
    return " ".join(words[:1] + [w.lower() if w[1:].islower() else w for w in words[1:]])


#: Channel kinds left out of the channel list: scalars, shown in the parameters table instead.
SCALAR_KINDS = ("parameter",)


def group_channels(channels: Mapping[str, Channel], *, untracked: Iterable[str] = ()) -> list[ChannelGroup]:
    """Pair the channels left/right under clinical names, section by section (:data:`SECTIONS`).

    Within a section the report's order comes first, then the order of writing. Scalar channels
    (kind ``"parameter"``) are left out. A side-less time series and its per-side normalised
    copies (``"Rotation PelvicTil"``, ``"L.Rotation PelvicTil"``) form one group. Groups of a DOF
    in ``untracked`` (``"TrunkTilt"``) get ``tracked=False``.
    """
    untracked = frozenset(untracked)
    members: dict[str, dict[str, str]] = {}
    meta: dict[str, dict] = {}
    for position, (label, channel) in enumerate(channels.items()):
        if channel.kind in SCALAR_KINDS:
            continue
        side = channel.side if channel.side in ("L", "R") else ""
        base = _base_of(label, channel)
        if base is not None:
            key = f"{base[0]}:{base[1]}"
            name, ylabel, order = clinical_name(*base)
            section = _SECTION_OF_KIND[base[0]]
        else:
            key = strip_side(label, side)
            name, ylabel, order = _other_name(key), "", 10_000
            section = _SECTION_OF_KIND.get(channel.kind, "other") if channel.kind == "grf" else "other"
        if key in members and side in members[key]:  # two channels collapse to one key: keep both
            key, name = label, _other_name(label)
        if key not in members:
            members[key] = {}
            meta[key] = dict(name=name, ylabel=ylabel, order=(order, position), section=section, unit=channel.unit,
                             kind=channel.kind, base=base[1] if base else "")
        members[key][side] = label
    rank = {s: i for i, (s, _) in enumerate(SECTIONS)}
    groups = []
    for key in sorted(members, key=lambda k: (rank[meta[k]["section"]], meta[k]["order"])):
        m = meta[key]
        sides = members[key]
        groups.append(ChannelGroup(
            key=key, name=m["name"], section=m["section"], labels={s: sides[s] for s in ("L", "R", "") if s in sides},
            unit=m["unit"], kind=m["kind"], ylabel=m["ylabel"], tracked=m["base"] not in untracked,
            mirror_left=m["base"] in MIRRORED_ON_LEFT and m["kind"] in ("angle", "moment")))
    return groups


def untracked_dofs(results: TrialResults, results_dir: Path | None = None) -> frozenset[str]:
    """Base names of the DOFs the subject model did not solve (``{"TrunkTilt", "TrunkFlex", "TrunkRot"}``).

    The subject model file the results were computed with (``provenance.model_file.path`` of the
    sidecar, tried as written and then by name in ``results_dir``) lists them: ``dof_active``
    False (``model/calibrate.py``: the trunk without trunk markers). Without the model file, a
    rotational DOF whose angle never moves over the trial (peak-to-peak below 1e-9 deg: it is the
    static pose that inverse kinematics holds for an inactive DOF) is taken as not tracked.
    """
    model = _model_file(results, results_dir)
    if model is not None:
        names, active = model.get("dof_names"), model.get("dof_active")
        if isinstance(names, list) and isinstance(active, list) and len(names) == len(active):
            return frozenset(_dof_base(n) for n, a in zip(names, active) if not a)
    frozen = set()
    for label, channel in results.channels.items():
        if channel.kind != "angle" or label[:2] in ("L.", "R."):
            continue
        dof = dof_of(label)
        data = np.asarray(channel.data, dtype=float)
        finite = data[np.isfinite(data)]
        if dof is not None and finite.size > 10 and np.ptp(finite) < 1e-9:
            frozen.add(_dof_base(dof))
    return frozenset(frozen)


def _dof_base(dof: str) -> str:
    return dof[1:] if dof[0] in "LR" and dof[1:4] in ("Hip", "Kne", "Ank") else dof


def _model_file(results: TrialResults, results_dir: Path | None) -> dict | None:
    """The subject model file (JSON) named by the results' provenance, or None."""
    path = results.provenance.model_file
    if not path:
        return None
    candidates = [Path(path)]
    if results_dir is not None:
        candidates.append(results_dir / Path(path).name)
    for candidate in candidates:
        try:
            return json.loads(candidate.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
    return None


def filter_groups(groups: Iterable[ChannelGroup], query: str) -> list[ChannelGroup]:
    """The groups whose name, section, labels or kind contain every word of ``query`` (case-insensitive)."""
    words = query.lower().split()
    return [g for g in groups if all(w in g.search_text for w in words)]


def default_group(groups: Iterable[ChannelGroup], channels: Mapping[str, Channel],
                  previous: str | None = None) -> ChannelGroup | None:
    """The group to show first: ``previous`` (a key) when the trial has it, else knee flexion,
    else the first tracked group with cycles, else the first group."""
    groups = list(groups)
    if not groups:
        return None
    for key in (previous, "angle:KneeFlex"):
        for g in groups:
            if key is not None and g.key == key:
                return g
    for g in groups:
        if g.tracked and g.has_cycles(channels):
            return g
    return groups[0]
