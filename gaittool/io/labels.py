"""Marker label mapping: lab marker-set names onto the HBM-Gait names.

Labs name the same anatomical landmark in many ways: Plug-in Gait (``LASI``,
``LKNE``, ``LANK``, ``LTOE``), CGM2 (``LKNM``, ``LMED``, ``LSMH``, ``LVMH``),
dotted names (``L.ASIS``, ``R.Knee.Medial``, ``R.Ankle.Lat``; Fukuchi 2018 and
the OpenSim tutorial data), Qualisys/IOR names (``L_IAS``, ``L_FLE``, ``L_FAL``)
and D-Flow's HBM names themselves. :func:`map_labels` maps each file label onto
the HBM-Gait name (reference manual marker table: LASIS RASIS LPSIS RPSIS LLTHI
LLEK LMEK LLSHA LLM LMM LHEE LMT2 LMT5, the same with R, C7 T10 XIPH JN).

Rules, in order of precedence:

1. a user map (``{file label: HBM name}``, from session.toml ``[labels]``) wins;
2. a label already spelled as an HBM name keeps it;
3. the built-in alias tables below; where two file labels map onto the same
   HBM name, the alias with the higher priority wins (CGM2 ``LSMH``, the 2nd
   metatarsal head, beats Plug-in Gait ``LTOE`` for LMT2) and the loser keeps
   its own name;
4. every other label is kept under its own name (the ``Subject:`` prefix stripped).

``SACR`` (Plug-in Gait) and ``V.Sacral`` (OpenSim) stand in for both PSIS
markers: :func:`apply_label_map` copies the sacral trajectory into LPSIS and
RPSIS where the file has no PSIS markers (the pelvis then has three distinct
markers; the two PSIS coincide at the sacrum, as Plug-in Gait assumes).

``R.Toe.Tip`` / ``L.Toe.Tip`` (the OpenSim tutorial's toe markers, on the tip of the 2nd toe)
stand in for MT2 where the marker set has no 2nd-metatarsal marker: with the lowest priority
of any MT2 alias, they give way to ``RMT2``, ``R.MT2``, ``RSMH`` or ``RTOE``. The foot's long
axis then runs heel -> toe tip instead of heel -> 2nd metatarsal head; both lie in the foot's
sagittal plane, so the axis direction is close, while the toe length shifts the foot's
distal end. :func:`stand_in_note` says so in a sentence for the session warnings.

Matching is case-insensitive.
"""
from __future__ import annotations

from typing import Iterable, Mapping

import numpy as np

HBM_MARKERS: tuple[str, ...] = (
    "LASIS", "RASIS", "LPSIS", "RPSIS",
    "LLTHI", "LLEK", "LMEK", "LLSHA", "LLM", "LMM", "LHEE", "LMT2", "LMT5",
    "RLTHI", "RLEK", "RMEK", "RLSHA", "RLM", "RMM", "RHEE", "RMT2", "RMT5",
    "C7", "T10", "XIPH", "JN",
)
"""The HBM-Gait marker names (reference manual marker table)."""

SACRAL_LABELS: tuple[str, ...] = ("SACR", "V.SACRAL", "SACRUM", "S1", "V_SACRAL")
"""Labels of a single sacral marker that may stand in for LPSIS and RPSIS."""

# Side-templated aliases: "{S}" is the side letter (L/R), "{Side}" the word (Left/Right).
# Each entry: (alias template, HBM name template without side, priority, marker set).
# Higher priority wins when two file labels claim the same HBM name.
_SIDED_ALIASES: tuple[tuple[str, str, int, str], ...] = (
    # Plug-in Gait / CGM1
    ("{S}ASI", "ASIS", 5, "Plug-in Gait"),
    ("{S}PSI", "PSIS", 5, "Plug-in Gait"),
    ("{S}THI", "LTHI", 5, "Plug-in Gait"),
    ("{S}KNE", "LEK", 5, "Plug-in Gait"),
    ("{S}TIB", "LSHA", 5, "Plug-in Gait"),
    ("{S}ANK", "LM", 5, "Plug-in Gait"),
    ("{S}HEE", "HEE", 5, "Plug-in Gait"),
    ("{S}TOE", "MT2", 3, "Plug-in Gait"),       # 2nd metatarsal head region (PiG manual)
    # CGM2
    ("{S}KNM", "MEK", 6, "CGM2"),
    ("{S}MED", "MM", 6, "CGM2"),
    ("{S}SMH", "MT2", 6, "CGM2"),               # 2nd metatarsal head: preferred over TOE
    ("{S}VMH", "MT5", 6, "CGM2"),
    # Dotted names (Fukuchi 2018 / Cortex, OpenSim tutorial)
    ("{S}.ASIS", "ASIS", 5, "dotted"),
    ("{S}.PSIS", "PSIS", 5, "dotted"),
    ("{S}.Thigh", "LTHI", 4, "dotted"),
    ("{S}.Thigh.Lat", "LTHI", 5, "dotted"),
    ("{S}.Knee", "LEK", 4, "dotted"),
    ("{S}.Knee.Lat", "LEK", 5, "dotted"),
    ("{S}.Knee.Lateral", "LEK", 5, "dotted"),
    ("{S}.Knee.Medial", "MEK", 5, "dotted"),
    ("{S}.Knee.Med", "MEK", 5, "dotted"),
    ("{S}.Shank", "LSHA", 4, "dotted"),
    ("{S}.Shank.Lat", "LSHA", 5, "dotted"),
    ("{S}.Ankle", "LM", 4, "dotted"),
    ("{S}.Ankle.Lat", "LM", 5, "dotted"),
    ("{S}.Ankle.Lateral", "LM", 5, "dotted"),
    ("{S}.Ankle.Medial", "MM", 5, "dotted"),
    ("{S}.Ankle.Med", "MM", 5, "dotted"),
    ("{S}.Heel", "HEE", 5, "dotted"),
    ("{S}.MT2", "MT2", 5, "dotted"),
    ("{S}.MT5", "MT5", 5, "dotted"),
    ("{S}.Toe.Lat", "MT5", 4, "OpenSim"),       # gait2392: lateral forefoot, 5th metatarsal head
    ("{S}.Toe.Tip", "MT2", 2, "OpenSim toe tip"),  # stand-in: only where no MT2 alias is present
    # Qualisys / IOR (Cappozzo 1995) names
    ("{S}_IAS", "ASIS", 5, "Qualisys"),
    ("{S}_IPS", "PSIS", 5, "Qualisys"),
    ("{S}_FLE", "LEK", 5, "Qualisys"),
    ("{S}_FME", "MEK", 5, "Qualisys"),
    ("{S}_FAL", "LM", 5, "Qualisys"),
    ("{S}_TAM", "MM", 5, "Qualisys"),
    ("{S}_FCC", "HEE", 5, "Qualisys"),
    ("{S}_FM2", "MT2", 5, "Qualisys"),
    ("{S}_FM5", "MT5", 5, "Qualisys"),
    ("{S}_THI", "LTHI", 4, "Qualisys"),
    ("{S}_TIB", "LSHA", 4, "Qualisys"),
    # Written-out words
    ("{Side}ASIS", "ASIS", 4, "words"),
    ("{Side}PSIS", "PSIS", 4, "words"),
    ("{Side}Heel", "HEE", 4, "words"),
)

_UNSIDED_ALIASES: tuple[tuple[str, str, int, str], ...] = (
    ("CLAV", "JN", 5, "Plug-in Gait"),
    ("STRN", "XIPH", 5, "Plug-in Gait"),
    ("C7", "C7", 9, "HBM"),
    ("T10", "T10", 9, "HBM"),
    ("CV7", "C7", 5, "Qualisys"),
    ("TV10", "T10", 5, "Qualisys"),
    ("SJN", "JN", 5, "Qualisys"),
    ("SXS", "XIPH", 5, "Qualisys"),
    ("JUGULAR", "JN", 4, "words"),
    ("XIPHOID", "XIPH", 4, "words"),
)


def _build_table() -> dict[str, tuple[str, int, str]]:
    table: dict[str, tuple[str, int, str]] = {}
    for template, target, prio, mset in _SIDED_ALIASES:
        for s, side in (("L", "Left"), ("R", "Right")):
            alias = template.format(S=s, Side=side).upper()
            table[alias] = (s + target, prio, mset)
    for alias, target, prio, mset in _UNSIDED_ALIASES:
        table[alias.upper()] = (target, prio, mset)
    for name in HBM_MARKERS:
        table[name.upper()] = (name, 10, "HBM")
    return table


ALIASES: dict[str, tuple[str, int, str]] = _build_table()
"""Upper-cased alias -> (HBM name, priority, marker set)."""


def strip_prefix(label: str) -> str:
    """The label without a ``Subject:`` prefix and surrounding spaces (``"Jo:LASI"`` -> ``"LASI"``)."""
    return label.rsplit(":", 1)[-1].strip()


def map_labels(labels: Iterable[str], user_map: Mapping[str, str] | None = None) -> dict[str, str]:
    """Map file labels onto HBM-Gait names.

    Parameters
    ----------
    labels : iterable of str
        Marker labels as stored in the file (prefixes allowed).
    user_map : mapping of str to str, optional
        ``{file label: HBM name}`` that wins over the built-in tables. Keys match
        the label with or without its ``Subject:`` prefix, case-insensitively.

    Returns
    -------
    dict[str, str]
        ``{original label: canonical name}`` for every label; unmapped labels map
        onto their prefix-stripped selves. No two labels share a canonical name
        (a label that loses a tie keeps its own name).
    """
    labels = list(labels)
    user = {k.strip().upper(): v.strip() for k, v in (user_map or {}).items()}
    # candidate (canonical, priority) per label
    cand: dict[str, tuple[str, int]] = {}
    for lab in labels:
        bare = strip_prefix(lab)
        key = bare.upper()
        if lab.strip().upper() in user:
            cand[lab] = (user[lab.strip().upper()], 100)
        elif key in user:
            cand[lab] = (user[key], 100)
        elif key in ALIASES:
            target, prio, _ = ALIASES[key]
            cand[lab] = (target, prio)
        else:
            cand[lab] = (bare, 0)
    # resolve clashes: the highest priority keeps the canonical name
    winner: dict[str, tuple[int, str]] = {}
    for lab in labels:
        name, prio = cand[lab]
        if prio > 0 and (name not in winner or prio > winner[name][0]):
            winner[name] = (prio, lab)
    out: dict[str, str] = {}
    taken: set[str] = set()
    for lab in labels:
        name, prio = cand[lab]
        if prio > 0 and winner[name][1] == lab:
            out[lab] = name
            taken.add(name)
    for lab in labels:
        if lab in out:
            continue
        own = strip_prefix(lab)
        unique, k = own, 2
        while unique in taken:
            unique = f"{own}_{k}"
            k += 1
        out[lab] = unique
        taken.add(unique)
    return out


#: Marker sets whose alias stands in for a different landmark, and what to tell the user.
STAND_INS: dict[str, str] = {
    "OpenSim toe tip": "the toe tip stands in for the 2nd metatarsal head (the marker set has no MT2)",
}


def stand_in_note(label: str, name: str) -> str:
    """A sentence when ``label`` was mapped onto ``name`` as a stand-in (``""`` otherwise)."""
    hit = ALIASES.get(strip_prefix(label).upper())
    if hit is None or hit[0] != name or hit[2] not in STAND_INS:
        return ""
    return f"{name} is taken from {strip_prefix(label)}: {STAND_INS[hit[2]]}"


def stand_in_warnings(original_labels: Mapping[str, str]) -> list[str]:
    """One sentence per HBM marker taken from a stand-in label (e.g. the OpenSim toe tip for MT2);
    ``original_labels`` is a Trial's HBM name -> file label."""
    return [note for name, label in sorted(original_labels.items()) if (note := stand_in_note(label, name))]


def marker_set_of(label: str) -> str:
    """Name of the built-in marker set an alias comes from (``""`` if unknown)."""
    hit = ALIASES.get(strip_prefix(label).upper())
    return hit[2] if hit else ""


def apply_label_map(
    markers: Mapping[str, np.ndarray], user_map: Mapping[str, str] | None = None
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Rename marker trajectories by :func:`map_labels`; let a sacral marker stand in for absent PSIS.

    Parameters
    ----------
    markers : mapping of str to (T, 3) ndarray
        Trajectories keyed by file label.
    user_map : mapping, optional
        See :func:`map_labels`.

    Returns
    -------
    markers : dict[str, (T, 3) ndarray]
        Keyed by canonical name (arrays are shared, not copied). LPSIS/RPSIS are
        copies of the sacral marker where the file has no PSIS of that side.
    original_labels : dict[str, str]
        Canonical name -> file label, for every renamed or stand-in marker.
    """
    mapping = map_labels(markers.keys(), user_map)
    out: dict[str, np.ndarray] = {}
    original: dict[str, str] = {}
    for lab, name in mapping.items():
        out[name] = markers[lab]
        if name != lab:
            original[name] = lab
    sacral = next((lab for lab in markers if strip_prefix(lab).upper() in SACRAL_LABELS), None)
    if sacral is not None:
        for psis in ("LPSIS", "RPSIS"):
            if psis not in out:
                out[psis] = np.array(markers[sacral], dtype=float, copy=True)
                original[psis] = sacral
    return out, original
