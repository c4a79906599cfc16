"""Build the output :class:`~gaittool.data.Channel` objects from the stage outputs.

Time series are at the marker rate (T frames, axis 0); per-cycle data are (n, 101): the channel
linearly interpolated at 0, 1, ..., 100 % of each gait cycle (heel strike to the next ipsilateral
heel strike). Kinematic channels use the cycles with ``valid_kinematics``; kinetic and muscle
channels only the cycles with ``valid_kinetics`` (a side-less kinetic channel, the trunk, also needs
both feet's loads known over the cycle, else that cycle's row is NaN). Clinical signs and offsets come from
``kinematics/angles.py``; labels, units and kinds from ``io/channel_labels.py``.
NaN policy: NaN in a time series propagates to the cycle samples next to it; nothing is filled.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gaittool.kinematics.angles import power_per_kg, q_to_clinical, tau_to_clinical
from gaittool.dofs import DOF_NAMES
from gaittool.io import channel_labels as L
from gaittool.gait.cycles import CycleSampler
from gaittool.io.channel_labels import KINETIC_KINDS
from gaittool.data import Channel, Cycle, Dynamics, GaitAnalysis, GroundReactions, Kinematics, MuscleResult

G = 9.80665  # m/s², standard gravity for % body weight

#: Per-cycle data are held as float32 (7 significant digits): every channel's written decimals need
#: |x| 10^d < 2^24 (a 3,000 N force at 3 decimals: 3e6), and the cycles of a 10-minute trial's 380
#: channels take ~85 MB instead of ~170 (issue 19's 500 MB bound on the whole report).
CYCLE_DTYPE = np.float32
_AXES = ("X", "Y", "Z")


def channel_cycles(kind: str, side: str, cycles: Sequence) -> list[Cycle]:
    """The gait cycles a channel of ``kind`` and ``side`` is normalised on, in time order.

    Kinetic kinds (:data:`KINETIC_KINDS`) use the side's cycles with ``valid_kinetics``,
    the others those with ``valid_kinematics``.
    """
    flag = "valid_kinetics" if kind in KINETIC_KINDS else "valid_kinematics"
    out = []
    for c in cycles:
        if c.side == side and getattr(c, flag):
            out.append(c)
    return sorted(out, key=lambda c: c.start)


class _Builder:
    """Collects channels in writing order; attaches cycles by side and validity."""

    def __init__(self, time: np.ndarray, rate: float, gait: GaitAnalysis | None):
        self.time, self.rate, self.gait = time, rate, gait
        self.out: dict[str, Channel] = {}
        self._samplers: dict[tuple, CycleSampler] = {}
        self._chosen: dict[tuple, list] = {}

    def _cycles(self, kind: str, side: str) -> list:
        """:func:`channel_cycles` of the trial's cycles, found once per kind and side."""
        if (kind, side) not in self._chosen:
            self._chosen[kind, side] = channel_cycles(kind, side, self.gait.cycles)
        return self._chosen[kind, side]

    def _normalise(self, data: np.ndarray, chosen: list) -> np.ndarray:
        """Cycles of ``data`` on ``chosen``, as float32 (:data:`CYCLE_DTYPE`); one sampler per cycle set."""
        key = tuple((c.start, c.end) for c in chosen)
        if key not in self._samplers:
            self._samplers[key] = CycleSampler(self.time, chosen)
        return self._samplers[key](data).astype(CYCLE_DTYPE)

    def add(self, label: str, data: np.ndarray, *, cycles: bool = False, row_ok=None) -> None:
        """Add a time series; with ``cycles`` also its normalised data (per-side copies when side-less).

        ``row_ok(cycle) -> bool`` blanks (NaN) the cycles of a side-less channel that must not be used.
        """
        spec = L.lookup(label)
        data = np.asarray(data, dtype=float)
        side = spec.side if spec else ""
        unit = spec.unit if spec else ""
        kind = spec.kind if spec else "other"
        norm = None
        if cycles and self.gait is not None and side:
            norm = self._normalise(data, self._cycles(kind, side))
        self.out[label] = Channel(label, unit, side, self.rate, data, norm, kind)
        if cycles and self.gait is not None and not side:
            for s in ("L", "R"):
                chosen = self._cycles(kind, s)
                norm = self._normalise(data, chosen)
                if row_ok is not None:
                    norm[[not row_ok(c) for c in chosen]] = np.nan
                copy = L.cycle_label(label, s)
                self.out[copy] = Channel(copy, unit, s, self.rate, np.empty(0), norm, kind)


def build_channels(*, kinematics: Kinematics, dynamics: Dynamics | None = None, muscles: MuscleResult | None = None,
                   grf: GroundReactions | None = None, gait: GaitAnalysis | None = None, mass: float,
                   belt_speeds: dict | None = None, foot_progression: dict | None = None,
                   stability=None) -> dict[str, Channel]:
    """All output channels of one trial, by label, in writing order.

    Parameters
    ----------
    kinematics : Kinematics
        q (T, 21) rad/m, frame times (T,) s, marker residuals (T, M) m.
    dynamics : Dynamics or None
        tau (T, 21) N·m/N, per-foot loads and kinetic validity.
    muscles : MuscleResult or None
        Forces (T, 43) N and activations per side.
    grf : GroundReactions or None
        Plate force (T, P, 3) N, COP (T, P, 3) m, free moment (T, P, 3) N·m at the marker rate.
    gait : GaitAnalysis or None
        Cycles (for normalised data) and spatio-temporal parameters.
    mass : float, kg
        Body mass, for N·m/kg, W/kg and % body weight.
    belt_speeds : dict[str, (T,) float64] or None, m/s
        ``{"left": ..., "right": ...}`` or ``{"belt": ...}`` (``Trial.belt_speeds``).
    foot_progression : dict[str, (T,) float64] or None, deg
        Foot progression angle per side (``"L"``, ``"R"``), in-toeing positive (manual §6), in
        degrees as :func:`gaittool.gait.parameters.foot_progression` returns it.
    stability : gaittool.gait.stability.Stability or None
        Whole-body CoM (T, 3) m, extrapolated CoM and margins of stability (T,) m.

    Returns
    -------
    dict[str, Channel]
        Angles deg, moments N·m/kg, powers W/kg, residuals N / N·m / mm, muscle forces N,
        activations F/Fmax, plate loads N / m / N·m, foot GRF % body weight, speeds m/s and
        spatio-temporal parameters (length-1 arrays, rate 0) in the units of ``labels.PARAMETERS``.
    """
    if not mass or mass <= 0:
        raise ValueError(f"mass must be positive, got {mass}")
    time = np.asarray(kinematics.time, dtype=float)
    b = _Builder(time, float(kinematics.rate), gait)

    angles = q_to_clinical(kinematics.q)
    for dof in DOF_NAMES[3:]:
        b.add(L.angle_label(dof), angles[dof], cycles=True)
    for side in ("L", "R"):
        if foot_progression and side in foot_progression:
            b.add(L.progression_label(side), np.asarray(foot_progression[side], dtype=float), cycles=True)
    for i, dof in enumerate(DOF_NAMES[:3]):
        b.add(L.position_label(dof), kinematics.q[:, i])

    if dynamics is not None:
        valid = {s: np.asarray(dynamics.kinetics_valid.get(s, np.ones(len(time), bool)), bool) for s in ("L", "R")}

        both: dict[tuple[float, float], bool] = {}   # by cycle: asked once per side-less kinetic channel

        def both_valid(c: Cycle) -> bool:
            if (c.start, c.end) not in both:
                inside = (time >= c.start - 1e-9) & (time < c.end - 1e-9)   # the end frame is the next cycle's
                both[c.start, c.end] = bool(np.all(valid["L"][inside] & valid["R"][inside]))
            return both[c.start, c.end]

        moments = tau_to_clinical(dynamics.tau, mass=mass)
        for dof in DOF_NAMES[6:]:
            b.add(L.moment_label(dof), moments[dof], cycles=True, row_ok=both_valid)
        powers = power_per_kg(dynamics.tau, kinematics.qd, mass=mass)
        for dof in DOF_NAMES[6:]:
            b.add(L.power_label(dof), powers[dof], cycles=True, row_ok=both_valid)
        for j, (quantity, axis) in enumerate((q, a) for q in ("Force", "Moment") for a in _AXES):
            b.add(L.pelvis_residual_label(quantity, axis), dynamics.tau[:, j])

    if muscles is not None:
        for side in ("R", "L"):
            for k, dof in enumerate(muscles.muscle_dofs.get(side, ())):
                b.add(L.reserve_label(DOF_NAMES[dof]), muscles.reserve[side][:, k])
        for quantity, table in (("Force", muscles.force), ("Activation", muscles.activation)):
            for side in ("R", "L"):
                if side in table:
                    for m, name in enumerate(muscles.names):
                        b.add(L.muscle_label(quantity, name, side), table[side][:, m], cycles=True)

    if grf is not None:
        for p in range(len(grf.plate_names)):
            for quantity, arr in (("Force", grf.force), ("COP", grf.cop), ("Moment", grf.free_moment)):
                for a, axis in enumerate(_AXES):
                    b.add(L.plate_label(p, quantity, axis), arr[:, p, a])
    foot_force = _foot_forces(dynamics, grf)
    for side in ("R", "L"):
        if side in foot_force:
            for a, axis in enumerate(_AXES):
                b.add(L.foot_grf_label(side, axis), foot_force[side][:, a] / (mass * G) * 100.0, cycles=True)

    for key, side in (("belt", ""), ("left", "L"), ("right", "R")):
        if belt_speeds and key in belt_speeds:
            b.add(L.belt_label(side), belt_speeds[key])

    if gait is not None:
        for name, by_side in gait.parameters.items():
            for side, stats in by_side.items():
                mean = float(stats[0]) if stats is not None and stats[0] is not None else np.nan
                label = L.parameter_label(name, side)
                spec = L.lookup(label)
                mean *= L.PARAMETER_SCALE.get(name, 1.0)
                b.out[label] = Channel(label, spec.unit if spec else "", side, 0.0, np.array([mean]), None, "parameter")

    if stability is not None:
        for a, axis in enumerate(_AXES):
            b.add(f"CoM.{axis}", stability.com[:, a])
        for a, axis in enumerate(_AXES[:2]):
            b.add(f"XCoM.{axis}", stability.xcom[:, a])
        b.add("MoS.AP", stability.mos_ap)
        b.add("MoS.ML", stability.mos_ml)

    if kinematics.marker_residuals is not None and len(kinematics.marker_labels):
        b.add(L.marker_residual_label("RMS"), np.asarray(kinematics.frame_rms, dtype=float) * 1000.0)
        for m, marker in enumerate(kinematics.marker_labels):
            b.add(L.marker_residual_label(marker), kinematics.marker_residuals[:, m] * 1000.0)
    return b.out


def _foot_forces(dynamics: Dynamics | None, grf: GroundReactions | None) -> dict[str, np.ndarray]:
    """(T, 3) N force of the ground on each foot: the inverse-dynamics foot loads where known,
    else the sum of the plates assigned to the foot (0 where no plate is assigned)."""
    if dynamics is not None and dynamics.foot_loads:
        return {s: np.asarray(w, dtype=float)[:, :3] for s, w in dynamics.foot_loads.items() if s in ("L", "R")}
    if grf is None:
        return {}
    out = {}
    force = np.nan_to_num(np.asarray(grf.force, dtype=float))
    for code, side in ((0, "R"), (1, "L")):
        mask = (np.asarray(grf.foot_assignment) == code)[:, :, None]
        out[side] = np.sum(np.where(mask, force, 0.0), axis=1)
    return out
