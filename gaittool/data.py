"""The data passed between pipeline stages: frozen dataclasses of NumPy arrays.

Every stage returns one of these and never mutates its input; the results store
(``results/store.py``, .mox + sidecar) writes them, and the report and TUI read them.
Axis 0 is the frame (T). SI units inside (DESIGN.md §3).
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np


@dataclass(frozen=True)
class Kinematics:
    """Output of inverse kinematics + filtering for one trial.

    Attributes
    ----------
    q, qd, qdd : (T, 21) float64
        Generalised coordinates (m, rad), velocities and accelerations, model convention,
        DESIGN DOF order; NaN where the DOF could not be determined (long gap).
    rate : float, Hz
    time : (T,) float64, s
    q_raw : (T, 21) float64
        Unfiltered IK solution.
    marker_labels : tuple[str, ...]
        Model marker order for ``marker_residuals``.
    marker_residuals : (T, M) float64, m
        Distance between measured and model marker per frame; NaN where the marker is missing.
    frame_rms : (T,) float64, m
        Per-frame RMS marker residual over the markers present.
    dof_status : (T, 21) int8
        0 solved, 1 bridged by the smoother (short gap), 2 missing (long gap, NaN).
    outliers : tuple[tuple[str, int, int], ...]
        (marker, first_frame, last_frame) runs down-weighted as jumps/ghosts.
    iterations : (T,) int
        LM iterations per frame.
    cutoff_hz : float
    filter_mode : str  ("zero-lag" or "causal")
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    rate: float
    time: np.ndarray
    q_raw: np.ndarray
    marker_labels: tuple[str, ...]
    marker_residuals: np.ndarray
    frame_rms: np.ndarray
    dof_status: np.ndarray
    outliers: tuple = ()
    iterations: np.ndarray | None = None
    cutoff_hz: float = 6.0
    filter_mode: str = "zero-lag"


@dataclass(frozen=True)
class GroundReactions:
    """Ground reaction loads per plate, resampled to the marker rate and filtered.

    Attributes
    ----------
    force : (T, P, 3) float64, N
        Force of the plate on the body, canonical lab frame.
    cop : (T, P, 3) float64, m
        Centre of pressure on the plate surface; NaN below the force threshold.
    free_moment : (T, P, 3) float64, N·m
        Free moment about the COP (vertical in practice).
    plate_names : tuple[str, ...]
    foot_assignment : (T, P) int8
        -1 no contact / unassigned, 0 right foot, 1 left foot.
    invalid_contacts : tuple[tuple[int, str, int, int, str], ...]
        (plate, side, first_frame, last_frame, reason) of contacts that must not be used for kinetics.
    vertical_unfiltered : (T, P) float64 or None, N
        Vertical force at the marker rate before the low-pass filter, for contact (event) timing:
        the filter smears the heel-strike edge by a frame or two.
    vertical_analog : tuple of (Ta_p,) float64, N
        Per plate, the unfiltered normal force at its analog rate (``analog_rates``), so that
        contact times can be found to the analog sample rather than the marker frame.
    analog_rates : tuple of float, Hz
    """

    force: np.ndarray
    cop: np.ndarray
    free_moment: np.ndarray
    plate_names: tuple[str, ...]
    foot_assignment: np.ndarray
    invalid_contacts: tuple = ()
    vertical_unfiltered: np.ndarray | None = None
    vertical_analog: tuple = ()
    analog_rates: tuple = ()


@dataclass(frozen=True)
class Dynamics:
    """Output of inverse dynamics.

    Attributes
    ----------
    tau : (T, 21) float64
        Generalised forces in model sign convention: N for PelvisX..Z, N·m otherwise;
        tau[:, :6] is the residual wrench of the outside world on the pelvis, world
        Cartesian components (force N, moment N·m about the pelvis origin).
    power : (T, 21) float64, W
        tau * qd per DOF (the pelvis entries are left NaN: not joint powers).
    foot_loads : dict[str, (T, 6) float64]
        Total external wrench applied to each foot ("R", "L"): force N, moment N·m about the lab origin.
    kinetics_valid : dict[str, (T,) bool]
        Per side, whether the foot's external load is fully known (clean plate contact or swing).
    mass : float, kg
    """

    tau: np.ndarray
    power: np.ndarray
    foot_loads: dict
    kinetics_valid: dict
    mass: float


@dataclass(frozen=True)
class MuscleResult:
    """Static-optimisation muscle forces for both legs.

    Attributes
    ----------
    names : tuple[str, ...]
        gait2392 muscle names without side suffix (43), in the polynomial file's order.
    force : dict[str, (T, 43) float64], N
        Per side ("R", "L").
    activation : dict[str, (T, 43) float64]
        F / Fmax per side.
    reserve : dict[str, (T, 6) float64], N·m
        Reserve actuator moments on the side's muscle DOFs (hip flex, ab/ad, rot, knee, ankle flex, pron).
    muscle_dofs : dict[str, tuple[int, ...]]
        DOF indices the reserves act on, per side.
    solver_paths : dict[str, float]
        Fraction of the solved leg-frames per solver path ("active_set_certified", "piqp").
    """

    names: tuple[str, ...]
    force: dict
    activation: dict
    reserve: dict
    muscle_dofs: dict
    solver_paths: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Cycle:
    """One gait cycle of one side: heel strike to the next ipsilateral heel strike."""

    side: str
    start: float          # s
    end: float            # s
    foot_off: float       # s, NaN if not detected
    valid_kinematics: bool
    valid_kinetics: bool
    reason: str = ""      # why excluded (kinematics and/or kinetics), empty when valid


@dataclass(frozen=True)
class GaitAnalysis:
    """Events, cycles and spatio-temporal parameters of one trial.

    ``events`` are :class:`gaittool.io.trial.Event` with their method; ``parameters`` maps a
    parameter name (see ``gait/parameters.py``) to ``{"L": (mean, sd, n), "R": (...), "": (...)}``
    in SI units; ``disagreements`` lists (side, label, time, methods, frames) of events whose
    detectors disagree by more than the tolerance; ``notes`` says what could not be computed.
    """

    events: tuple
    cycles: tuple[Cycle, ...]
    parameters: dict
    disagreements: tuple = ()
    notes: tuple[str, ...] = ()
    per_cycle: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Channel:
    """One output signal as it is stored in a results file.

    Attributes
    ----------
    label : str
        GRAIL-style label (``"Rotation LKneeFlex"``, ``"Moment RHipFlex"``, ``"Walking.Speed"``...;
        the table is ``io/channel_labels.py``).
    unit : str
        Engineering unit as written (``"deg"``, ``"Nm/kg"``, ``"W/kg"``, ``"N"``, ``"m/s"``, ``"m"``, ``"s"``...).
    side : str
        ``"L"``, ``"R"`` or ``""``.
    rate : float, Hz
    data : (T,) float64
        Time series (NaN where missing); a scalar parameter is a length-1 array.
    cycles : (n, 101) float or None
        Time-normalised cycles (0..100 % of the gait cycle) of this channel's side: float32 as the
        pipeline builds them (``results.channels.CYCLE_DTYPE``: 7 digits, more than any channel
        writes), float64 as read from a .mox.
    kind : str
        ``"angle"``, ``"moment"``, ``"power"``, ``"force"``, ``"activation"``, ``"grf"``, ``"speed"``,
        ``"parameter"``, ``"residual"`` or ``"other"``.
    """

    label: str
    unit: str
    side: str
    rate: float
    data: np.ndarray
    cycles: np.ndarray | None = None
    kind: str = "other"

    @property
    def cycles_mean(self) -> np.ndarray | None:
        """(101,) mean over cycles, ignoring NaN, or None. Gap-free cycles take ``np.mean``: the same
        sums and divisions as ``np.nanmean`` without its NaN-replaced copy."""
        if self.cycles is None or len(self.cycles) == 0:
            return None
        return np.mean(self.cycles, axis=0) if np.isfinite(self.cycles).all() else np.nanmean(self.cycles, axis=0)

    @property
    def cycles_sd(self) -> np.ndarray | None:
        """(101,) SD over cycles ignoring NaN (ddof=1 where n > 1, else zeros), or None (``np.std``
        where gap-free, as for the mean)."""
        if self.cycles is None or len(self.cycles) == 0:
            return None
        if len(self.cycles) == 1:
            return np.zeros(self.cycles.shape[1])
        std = np.std if np.isfinite(self.cycles).all() else np.nanstd
        return std(self.cycles, axis=0, ddof=1)


@dataclass(frozen=True)
class Provenance:
    """Where a trial's results come from (the sidecar's ``provenance``; ``results/store.py`` writes and reads it).

    Attributes
    ----------
    gaittool_version : str
        The gaittool that wrote them ("" for a .mox without sidecar).
    inputs : dict[str, str]
        Path -> SHA-256 of every input file (the trial, the model file, session.toml).
    options : dict
        The options the results depend on (JSON-ready), compared by the up-to-date test.
    model_file, model_sha256 : str or None
        The subject model file and its SHA-256.
    created : str
        When they were written (ISO 8601, UTC).
    """

    gaittool_version: str = ""
    inputs: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    model_file: str | None = None
    model_sha256: str | None = None
    created: str = ""


@dataclass(frozen=True)
class Quality:
    """How far a trial's results can be trusted (the sidecar's ``quality``; ``results/store.py`` writes
    and reads it). Each section is None when the results do not record it; the fields are in the
    order the report and the TUI print them.

    Attributes
    ----------
    marker_residuals_mm : dict or None
        Marker -> ``{"mean", "max"}`` residual (mm, None where never seen) and ``missing_frames``.
    frame_rms_mm, ik_iterations : dict or None
        ``{"mean", "max"}`` of the per-frame RMS marker residual (mm) and of the IK iterations.
    bridged_frames, missing_frames : dict or None
        DOF -> frames bridged over a short marker gap / left missing (long gap).
    outliers : tuple or None
        ``(marker, first frame, last frame)`` runs down-weighted by the IK.
    filter : dict or None
        ``{"cutoff_hz", "mode"}`` of the kinematic low-pass.
    pelvis_residuals_measured_frames, pelvis_residuals : dict or None
        Pelvis residual force and moment (``force_rms_N``, ``force_max_N``, ``force_rms_percent_bw``,
        ``moment_rms_Nm``, ``moment_max_Nm``) over the frames with every load measured (with
        ``frames``), and over all frames (``dynamics/residuals.py``).
    kinetics_valid_frames : dict or None
        Side -> frames whose foot loads are known.
    reserves_Nm : dict or None
        Side -> DOF -> ``{"rms", "max_abs"}`` reserve moment (N·m) of the muscle solution.
    muscle_solver_paths : dict or None
        Solver path -> share of the frames it solved (``active_set_certified``, ``piqp``).
    event_disagreements : tuple or None
        ``(side, label, time, (method, method), frames)`` of events whose methods differ.
    calibration_warnings, notes : tuple of str or None
        The calibration's warnings and the gait analysis's notes, in words.
    other : dict
        Sections this version does not know (another tool's, a newer gaittool's), kept as they are.
    """

    marker_residuals_mm: dict | None = None
    frame_rms_mm: dict | None = None
    bridged_frames: dict | None = None
    missing_frames: dict | None = None
    outliers: tuple | None = None
    ik_iterations: dict | None = None
    filter: dict | None = None
    pelvis_residuals_measured_frames: dict | None = None
    pelvis_residuals: dict | None = None
    kinetics_valid_frames: dict | None = None
    reserves_Nm: dict | None = None
    muscle_solver_paths: dict | None = None
    event_disagreements: tuple | None = None
    calibration_warnings: tuple | None = None
    notes: tuple | None = None
    other: dict = field(default_factory=dict)

    def sections(self) -> list[tuple[str, object]]:
        """(name, value) of every recorded section, in print order, the unknown ones last."""
        known = [(f.name, getattr(self, f.name)) for f in fields(self) if f.name != "other"]
        return [(k, v) for k, v in known if v is not None] + list(self.other.items())


@dataclass(frozen=True)
class TrialResults:
    """Everything a results file (``TRIAL.mox`` + ``TRIAL.gaittool.json``) holds for one trial.

    Attributes
    ----------
    name : str
        Trial name (file stem).
    header : dict
        .mox viewer_header fields: ``patient`` dict (name, id, birth date, ...), ``trial`` dict,
        ``walking_velocity`` m/s, ``nr_of_samples``.
    channels : dict[str, Channel]
        By label, in writing order.
    sidecar : dict
        JSON-ready: ``parameters`` ({name: {side: [mean, sd, n]}}), ``subject`` (mass, height, sex),
        ``per_cycle``, ``stability``.
    path : str
        Path of the .mox file it was read from or written to ("" in memory).
    provenance : Provenance
        Version, input hashes, model file and options the results were made with.
    events : tuple of :class:`gaittool.io.trial.Event`
        Foot strikes and foot offs with the method that found them, in time order.
    cycles : tuple of Cycle
        Every gait cycle with its validity and exclusion reason, in time order per side.
    quality : Quality
        Residuals, gaps, reserves, solver paths, disagreements and notes.
    """

    name: str
    header: dict
    channels: dict
    sidecar: dict
    path: str = ""
    provenance: Provenance = field(default_factory=Provenance)
    events: tuple = ()
    cycles: tuple[Cycle, ...] = ()
    quality: Quality = field(default_factory=Quality)


# ------------------------------------------------------------------------------------ stage cache

_KIN_ARRAYS = ("q", "qd", "qdd", "q_raw", "marker_residuals", "frame_rms", "dof_status", "iterations")


def stage_arrays(kin: Kinematics, dyn: Dynamics | None = None, mus: MuscleResult | None = None) -> dict:
    """The kinematics, dynamics and muscle stages of one trial as flat named arrays (one ``.npz``,
    the pipeline's ``TRIAL.solve.npz``); :func:`stages_from_arrays` reads them back unchanged."""
    arrays = {k: getattr(kin, k) for k in _KIN_ARRAYS if getattr(kin, k) is not None}
    arrays["marker_labels"] = np.array(kin.marker_labels)
    arrays["kin_meta"] = np.array(json.dumps({"rate": kin.rate, "cutoff_hz": kin.cutoff_hz, "filter_mode": kin.filter_mode,
                                              "outliers": [list(o) for o in kin.outliers]}))
    if dyn is not None:
        arrays.update(tau=dyn.tau, power=dyn.power, dyn_meta=np.array(json.dumps({"mass": dyn.mass})))
        arrays.update({f"load_{s}": v for s, v in dyn.foot_loads.items()})
        arrays.update({f"valid_{s}": v for s, v in dyn.kinetics_valid.items()})
    if mus is not None:
        arrays["muscle_names"] = np.array(mus.names)
        for s in mus.force:
            arrays.update({f"force_{s}": mus.force[s], f"activation_{s}": mus.activation[s], f"reserve_{s}": mus.reserve[s]})
        arrays["mus_meta"] = np.array(json.dumps({"muscle_dofs": {s: list(d) for s, d in mus.muscle_dofs.items()},
                                                  "solver_paths": mus.solver_paths}))
    return arrays


def stages_from_arrays(arrays: Mapping, *, time: np.ndarray
                       ) -> tuple[Kinematics, Dynamics | None, MuscleResult | None]:
    """(Kinematics, Dynamics or None, MuscleResult or None) from :func:`stage_arrays`'s arrays;
    ``time`` (T,) s is the trial's. Raises KeyError or ValueError for arrays of another layout."""
    meta = json.loads(str(arrays["kin_meta"]))
    kin = Kinematics(**{k: arrays[k] for k in _KIN_ARRAYS if k in arrays}, rate=meta["rate"], time=time,
                     marker_labels=tuple(str(s) for s in arrays["marker_labels"]),
                     outliers=tuple(tuple(o) for o in meta["outliers"]),
                     cutoff_hz=meta["cutoff_hz"], filter_mode=meta["filter_mode"])
    dyn = mus = None
    if "tau" in arrays:
        sides = [s for s in "RL" if f"valid_{s}" in arrays]
        dyn = Dynamics(tau=arrays["tau"], power=arrays["power"],
                       foot_loads={s: arrays[f"load_{s}"] for s in "RL" if f"load_{s}" in arrays},
                       kinetics_valid={s: arrays[f"valid_{s}"] for s in sides},
                       mass=json.loads(str(arrays["dyn_meta"]))["mass"])
    if "muscle_names" in arrays:
        m = json.loads(str(arrays["mus_meta"]))
        sides = [s for s in "RL" if f"force_{s}" in arrays]
        mus = MuscleResult(names=tuple(str(s) for s in arrays["muscle_names"]),
                           force={s: arrays[f"force_{s}"] for s in sides},
                           activation={s: arrays[f"activation_{s}"] for s in sides},
                           reserve={s: arrays[f"reserve_{s}"] for s in sides},
                           muscle_dofs={s: tuple(d) for s, d in m["muscle_dofs"].items()},
                           solver_paths=m["solver_paths"])
    return kin, dyn, mus
