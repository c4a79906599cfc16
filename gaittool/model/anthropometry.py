"""Segment mass properties from de Leva (1996), Table 4, adjusted to joint centres.

Manual §4.6, equations (1)-(3): m = mperc/100 * m_total, r_CM = cmperc/100 * L along the
segment's long axis, I = m (L r/100)^2 on the diagonal. de Leva's radii are about the
sagittal (antero-posterior, our X), transverse (medio-lateral, our Y) and longitudinal
(our Z) axes. CM positions are fractions of the length from the proximal (upper) endpoint.

Source: de Leva P. (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters. J Biomech 29(9):1223-1230, Table 4. The 9 HBM segments lump de Leva's
segments as written in ``docs/decisions.md`` (thorax = upper trunk + head/neck + arms).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaittool.errors import InputError

#: de Leva 1996 Table 4: segment -> (mass %, CM % from proximal end, r_sag %, r_trans %, r_long %)
DE_LEVA: dict[str, dict[str, tuple[float, float, float, float, float]]] = {
    "male": {
        "head": (6.94, 50.02, 30.3, 31.5, 26.1),
        "upper_trunk": (15.96, 50.66, 50.5, 32.0, 46.5),
        "middle_trunk": (16.33, 45.02, 48.2, 38.3, 46.8),
        "lower_trunk": (11.17, 61.15, 61.5, 55.1, 58.7),
        "upper_arm": (2.71, 57.72, 28.5, 26.9, 15.8),
        "forearm": (1.62, 45.74, 27.6, 26.5, 12.1),
        "hand": (0.61, 79.00, 62.8, 51.3, 40.1),
        "thigh": (14.16, 40.95, 32.9, 32.9, 14.9),
        "shank": (4.33, 44.59, 25.5, 24.9, 10.3),
        "foot": (1.37, 44.15, 25.7, 24.5, 12.4),
    },
    "female": {
        "head": (6.68, 48.41, 27.1, 29.5, 26.1),
        "upper_trunk": (15.45, 50.50, 46.6, 31.4, 44.9),
        "middle_trunk": (14.65, 45.12, 43.3, 35.4, 41.5),
        "lower_trunk": (12.47, 49.20, 43.3, 40.2, 44.4),
        "upper_arm": (2.55, 57.54, 27.8, 26.0, 14.8),
        "forearm": (1.38, 45.59, 26.1, 25.7, 9.4),
        "hand": (0.56, 74.74, 53.1, 45.4, 33.5),
        "thigh": (14.78, 36.12, 36.9, 36.4, 16.2),
        "shank": (4.81, 44.16, 27.1, 26.7, 9.3),
        "foot": (1.29, 40.14, 29.9, 27.9, 13.9),
    },
}

#: de Leva 1996 Table 1 mean segment lengths (mm) over stature (male 1741 mm, female 1735 mm),
#: used for the head and arm segments that HBM lumps into the thorax, and for the foot's heel-to-toe-tip
#: length, which the markers do not give (:func:`foot_length`).
_LENGTH_RATIO = {
    "male": {"head": 242.9 / 1741, "upper_arm": 281.7 / 1741, "forearm": 268.9 / 1741, "hand": 86.2 / 1741,
             "foot": 258.1 / 1741, "shoulder_half_width": 0.129},
    "female": {"head": 243.7 / 1735, "upper_arm": 275.1 / 1735, "forearm": 264.3 / 1735, "hand": 78.0 / 1735,
               "foot": 228.3 / 1735, "shoulder_half_width": 0.121},
}


@dataclass(frozen=True)
class MassProperties:
    """Mass, centre of mass (segment frame, m) and inertia about the CM (segment frame, kg·m²)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def _sex(sex: str) -> str:
    s = (sex or "").strip().lower()
    if s in ("m", "male", "man"):
        return "male"
    if s in ("f", "female", "woman"):
        return "female"
    raise InputError("subject.sex", f"is {sex!r}, not male or female", "set sex = \"male\" or \"female\" in session.toml")


def segment_properties(segment: str, *, sex: str, body_mass: float, length: float,
                       proximal: np.ndarray, distal: np.ndarray) -> MassProperties:
    """Mass properties of one de Leva segment between two endpoints, in the segment's own frame.

    Manual §4.6, equations (1)-(3)::

        m    = mperc / 100 * M                                     (1)
        r_CM = p + cmperc / 100 * (d - p)                          (2)
        I    = m L^2 diag(r_sag, r_trans, r_long)^2 / 100^2        (3)

    with mperc, cmperc and the radii of gyration r (% of L) from de Leva's Table 4 for ``sex``; the
    radii are about the sagittal (X), transverse (Y) and longitudinal (Z) axes of the HBM segment frame.

    Parameters
    ----------
    segment : str
        A de Leva segment name (``"thigh"``, ``"shank"``, ``"foot"``, ``"upper_trunk"``, ...).
    sex : str
        ``"male"`` or ``"female"`` (``"m"``, ``"f"`` ... accepted).
    body_mass : float, kg
    length : float, m
        The segment length L the radii are scaled by (joint centre to joint centre).
    proximal, distal : (3,) float, m
        The segment's endpoints in its own frame (the CM lies on the line between them).

    Returns
    -------
    MassProperties
        ``mass`` kg; ``com`` (3,) m in the segment frame; ``inertia`` (3, 3) kg·m² about the CM.

    Source: de Leva P. (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters.
    J Biomech 29(9):1223-1230, Table 4.
    """
    mperc, cmperc, rs, rt, rl = DE_LEVA[_sex(sex)][segment]
    m = mperc / 100.0 * body_mass
    com = np.asarray(proximal, float) + cmperc / 100.0 * (np.asarray(distal, float) - np.asarray(proximal, float))
    inertia = m * length**2 * np.diag([rs, rt, rl]) ** 2 / 100.0**2
    return MassProperties(m, com, inertia)


def foot_length(*, sex: str, height: float, heel_to_mt2: float) -> float:
    """de Leva's foot length L (m), heel (HEEL) to the tip of the longest toe (TTIP), the segment his Table 4's
    CM % (44.15 male, 40.14 female) and radii refer to: L = (L_mean / stature_mean) * height from his Table 1
    (258.1 / 1741 mm male, 228.3 / 1735 mm female), at least the measured heel-to-MT2 distance.

    The foot's markers end at the MT2 head, about 72 % of the way to the toe tip: CM % of heel-to-MT2 put the
    foot's centre of mass ~35 mm too far back (19 instead of ~55 mm in front of the ankle of a 1.75 m man),
    and its weight's moment about the ankle in swing at a third of the normal one (issue 18)."""
    return max(_LENGTH_RATIO[_sex(sex)]["foot"] * float(height), float(heel_to_mt2))


def lump(parts: list[MassProperties]) -> MassProperties:
    """Combine rigidly attached parts: total mass, mass-weighted CM, parallel-axis inertia."""
    m = sum(p.mass for p in parts)
    com = sum(p.mass * p.com for p in parts) / m
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.com - com
        inertia += p.inertia + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return MassProperties(m, com, inertia)


def thorax_with_head_and_arms(*, sex: str, body_mass: float, height: float, thorax_length: float) -> MassProperties:
    """Thorax segment = de Leva upper trunk + head/neck + both arms, in the thorax frame.

    Upper trunk between the T10/T11 origin and the top of the thorax (z = thorax_length);
    head/neck stacked above it; arms hanging vertically from shoulders at
    +-shoulder_half_width * height, 0.9 * thorax_length up (documented approximation).
    """
    s = _sex(sex)
    r = _LENGTH_RATIO[s]
    top = np.array([0.0, 0.0, thorax_length])
    parts = [segment_properties("upper_trunk", sex=s, body_mass=body_mass, length=thorax_length,
                                proximal=top, distal=np.zeros(3))]
    head_len = r["head"] * height
    parts.append(segment_properties("head", sex=s, body_mass=body_mass, length=head_len,
                                    proximal=top + [0, 0, head_len], distal=top))
    for side in (1.0, -1.0):
        shoulder = np.array([0.0, side * r["shoulder_half_width"] * height, 0.9 * thorax_length])
        elbow = shoulder - [0, 0, r["upper_arm"] * height]
        wrist = elbow - [0, 0, r["forearm"] * height]
        finger = wrist - [0, 0, r["hand"] * height]
        for name, a, b in (("upper_arm", shoulder, elbow), ("forearm", elbow, wrist), ("hand", wrist, finger)):
            parts.append(segment_properties(name, sex=s, body_mass=body_mass, length=float(np.linalg.norm(b - a)),
                                            proximal=a, distal=b))
    return lump(parts)


def total_mass_fraction(sex: str) -> float:
    """Sum of de Leva mass percentages over the whole body (100 within rounding)."""
    t = DE_LEVA[_sex(sex)]
    return (t["head"][0] + t["upper_trunk"][0] + t["middle_trunk"][0] + t["lower_trunk"][0]
            + 2 * (t["upper_arm"][0] + t["forearm"][0] + t["hand"][0] + t["thigh"][0] + t["shank"][0] + t["foot"][0]))
