"""The session pipeline: calibrate -> solve (IK, filter, plates, ID, muscles, events) -> report.

Every stage is a plain function on plain data; this module ties them to a session folder,
caches what each stage wrote (``SESSION/gaittool/``) and reruns a stage only when its inputs
(file hashes) or options changed (DESIGN.md §1). The CLI, the batch runner and the TUI call
these functions.

Outputs per session: ``SUBJECT.model.json``; per walking trial ``TRIAL.mox`` +
``TRIAL.gaittool.json`` (results) and ``TRIAL.solve.npz`` (the stage arrays, so that
``events`` and ``report`` do not redo the IK); the PDF report.
"""
from __future__ import annotations

import functools
import json
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from gaittool._version import __version__
from gaittool.errors import GaitError, GaitWarning, InputError, SolveError, naming
from gaittool.io.atomic import atomic_path, output_errors
from gaittool.io.read import read_trial
from gaittool.io.plausibility import check_vertical_force
from gaittool.heap import release_free_heap
from gaittool.io.trial import Trial, file_hash
from gaittool.model.skeleton import Model
from gaittool.data import (Dynamics, GaitAnalysis, GroundReactions, Kinematics, MuscleResult, TrialResults,
                           stage_arrays, stages_from_arrays)
from gaittool.session import Session, load_session

Progress = Callable[[str, float], None]

#: The filter mode names of session.toml -> butter_lowpass.
_FILTER_MODE = {"zero-lag": "zero-lag", "state-variable": "causal", "causal": "causal"}


@dataclass(frozen=True)
class SolveOptions:
    """Options the results depend on (recorded in provenance; a change makes results stale)."""

    cutoff_hz: float = 6.0
    filter_mode: str = "zero-lag"
    muscles: bool = True
    use_file_events: bool = False
    assign_plates_by_belt: bool = True
    threshold_n: float = 20.0

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class TrialOutputs:
    """Everything the solve stage produced for one walking trial."""

    trial: Trial
    kinematics: Kinematics
    grf: GroundReactions | None
    dynamics: Dynamics | None
    muscles: MuscleResult | None
    gait: GaitAnalysis
    results: TrialResults
    path: Path


def _noop(stage: str, fraction: float) -> None:
    return None


def session_options(session: Session, **overrides) -> SolveOptions:
    """SolveOptions from session.toml, with explicit overrides (None values ignored)."""
    c = session.config
    opts = SolveOptions(cutoff_hz=float(c.filter.cutoff_hz), filter_mode=_FILTER_MODE[c.filter.mode],
                        muscles=bool(c.options.muscles), assign_plates_by_belt=bool(c.treadmill.assign_plates_by_belt))
    return replace(opts, **{k: v for k, v in overrides.items() if v is not None})


def _read(session: Session, path: Path) -> Trial:
    from gaittool.session import with_belt_speed

    f = session.config.frame
    trial = read_trial(path, label_map=session.config.labels or None, vertical=f.vertical, forward=f.forward)
    return with_belt_speed(trial, session.config)


_NAME_CHARS = 64
"""Longest subject part of a file name (a 100,000-character name must not reach the file system)."""


def _safe_name(text: str) -> str:
    """``text`` as a safe file-name part: ASCII letters, digits, ``-`` and ``_``, at most 64 characters
    (a longer text is cut and given 8 hex digits of its SHA-256, so names stay distinct)."""
    import hashlib

    safe = "".join(ch if (ch.isascii() and ch.isalnum()) or ch in "-_" else "_" for ch in text) or "subject"
    if len(safe) > _NAME_CHARS:
        safe = safe[: _NAME_CHARS - 9] + "_" + hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return safe


def _subject_name(session: Session) -> str:
    """The subject's name (else the session folder's) as a safe file-name part (:func:`_safe_name`)."""
    return _safe_name(str(session.subject.get("name") or session.folder.name))


def model_path(session: Session) -> Path:
    """Where the session's model file lives."""
    return session.out_dir / f"{_subject_name(session)}.model.json"


# ------------------------------------------------------------------------------------ calibrate

def _calibration_inputs(session: Session) -> dict[str, str]:
    files = [session.static, session.functional_hip_left, session.functional_hip_right,
             session.functional_knee_left, session.functional_knee_right, session.folder / "session.toml"]
    return {str(p): file_hash(p) for p in files if p is not None and Path(p).is_file()}


def calibrate_session(session: Session | str | Path, *, force: bool = False,
                      progress: Progress = _noop) -> tuple[Model, Path, bool]:
    """Calibrate the session's subject model, or reuse the model file when it is up to date.

    Returns (model, model file path, whether calibration ran).
    """
    from gaittool.model.calibrate import calibrate_static
    from gaittool.model.functional import functional_centres
    from gaittool.model.modelfile import load_model, save_model

    session = session if isinstance(session, Session) else load_session(session)
    if session.static is None:
        raise InputError(session.folder, "has no static trial",
                         "add one (a file name with 'static' or 'cal') or name it in session.toml [trials] static")
    out = model_path(session)
    inputs = _calibration_inputs(session)
    options = {"hip_method": session.config.options.hip_method, "segments": dict(session.config.segments),
               "angle_convention": session.config.options.angle_convention}
    if out.is_file() and not force:
        try:
            model = load_model(out)
            if model.calibration.get("inputs") == inputs and model.calibration.get("options") == options:
                return model, out, False
        except InputError:
            pass   # a damaged model file is simply recalibrated
    progress("calibrate", 0.0)
    static = _static_trial(session)
    functional = None
    if session.config.options.hip_method == "functional" or session.functional_knee_left or session.functional_knee_right:
        hip_trials = {}
        if session.config.options.hip_method == "functional":
            hip_trials = {s: _read(session, p) for s, p in (("L", session.functional_hip_left),
                                                             ("R", session.functional_hip_right)) if p}
            if not hip_trials:
                raise InputError(session.folder, "asks for functional hip centres but has no functional hip trial",
                                 "add the star-arc trials or set [options] hip_method = \"harrington\"")
        knee_trials = {s: _read(session, p) for s, p in (("L", session.functional_knee_left),
                                                          ("R", session.functional_knee_right)) if p}
        functional = functional_centres(hip_trials, knee_trials, static)
    subject = dict(session.subject)
    explicit = dict(session.config.segments)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GaitWarning)
        convention = session.config.options.angle_convention
        model = calibrate_static(static, subject, functional=functional, extra_segments=explicit or None,
                                 convention=convention)
        assignment = _extra_marker_assignment(session, model, explicit)
        if any(a["segment"] != a["static_segment"] for a in assignment.values()):
            segments = {**{m: a["segment"] for m, a in assignment.items()}, **explicit}
            model = calibrate_static(static, subject, functional=functional, extra_segments=segments,
                                     convention=convention)
    warned = list(session.warnings) + list(model.calibration.get("warnings", [])) + [
        f"extra marker {m}: {a['method']}" for m, a in assignment.items() if a["segment"] != a["static_segment"]]
    for w in caught:
        if str(w.message) not in warned:
            warned.append(str(w.message))
    model = replace(model, calibration={
        **model.calibration, "inputs": inputs, "options": options,
        "functional": functional.report if functional else {}, "conflicts": list(session.conflicts),
        "session_notes": list(session.notes), "extra_markers": assignment,
        "subject_estimates": {k: {"value": e["value"], "method": e["method"]} for k, e in session.estimates.items()},
        "warnings": warned})
    save_model(model, out)
    progress("calibrate", 1.0)
    return model, out, True


def _static_trial(session: Session) -> Trial:
    """The static trial as load_session read it (read once per run), else read now."""
    from gaittool.session import with_belt_speed

    if session.static_trial is not None and Path(session.static_trial.source) == Path(session.static):
        return with_belt_speed(session.static_trial, session.config)
    return _read(session, session.static)


def _extra_marker_assignment(session: Session, model: Model, explicit: dict) -> dict:
    """Extra markers' segments checked by rigidity over the functional and first two walking trials."""
    from gaittool.model.extra_markers import assign_by_rigidity
    from gaittool.model.markerset import HBM

    if all(n in HBM or n in explicit for n in model.marker_names):
        return {}
    paths = [p for p in (session.functional_hip_left, session.functional_hip_right, session.functional_knee_left,
                         session.functional_knee_right) if p] + list(session.walking[:2])
    trials = []
    for p in paths:
        try:
            trials.append(_read(session, p))
        except InputError:
            continue   # reported when the trial is solved
    return assign_by_rigidity(model, trials, explicit)


# ---------------------------------------------------------------------------------------- solve

def _foot_points(trial: Trial) -> dict[str, np.ndarray]:
    nan = np.full((trial.n_frames, 3), np.nan)
    return {s: np.stack([trial.markers.get(f"{s}{n}", nan) for n in ("HEE", "MT2", "MT5")], axis=1) for s in "RL"}


@functools.cache
def muscle_model_hash() -> str:
    """SHA-256 of the bundled muscle model (``muscles/data/gait2392_polynomials.json``): part of the
    stage cache's key, so that cached muscle forces are not reused after the model changes."""
    from gaittool.muscles.polynomial import DEFAULT_PATH

    return file_hash(DEFAULT_PATH)


def _cache_path(session: Session, trial_path: Path) -> Path:
    return session.out_dir / f"{Path(trial_path).stem}.solve.npz"


def mass_properties_hash(model: Model) -> str:
    """SHA-256 of the model's segment masses, centres of mass and inertias as this gaittool computes them from
    the model file's geometry: a model file of an older release (e.g. before the foot's de Leva length of
    2026-12-25) keeps its hash while its dynamics change, so the stage cache's key holds this too."""
    import hashlib

    arrays = np.concatenate([np.ravel(model.mass), np.ravel(model.com), np.ravel(model.inertia)])
    return hashlib.sha256(np.ascontiguousarray(arrays, dtype="<f8").tobytes()).hexdigest()


def _save_cache(path: Path, key: str, kin: Kinematics, dyn: Dynamics | None, mus: MuscleResult | None) -> None:
    with atomic_path(path, suffix=".npz") as tmp:
        # not compressed: float noise compresses by 30 % at 30x the time (0.9 s of 60 s)
        np.savez(tmp, key=np.array(key), **stage_arrays(kin, dyn, mus))


def _load_cache(path: Path, key: str, trial: Trial):
    """(Kinematics, Dynamics|None, MuscleResult|None) from the cache, or None when stale/absent."""
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["key"]) != key:
                return None
            return stages_from_arrays({k: z[k] for k in z.files}, time=trial.time)
    except (OSError, KeyError, ValueError, TypeError):
        return None


def solve_trial(session: Session, model: Model, model_file: Path, trial_path: Path, *,
                options: SolveOptions, force: bool = False, progress: Progress = _noop,
                shared_inputs: dict[str, str] | None = None) -> TrialOutputs:
    """Solve one walking trial and write its results (module docstring).

    Kinematics, dynamics and muscles are reused from ``TRIAL.solve.npz`` when its key (input
    hashes, options, version, the muscle model's hash, the model's mass properties) matches; plates,
    events and the results files are always redone.
    ``shared_inputs`` (:func:`shared_inputs`) are the model file's and session.toml's hashes, taken
    once per run by the caller that solves several trials; hashed here when None."""
    from gaittool.gait.parameters import analyse_gait

    name = Path(trial_path).stem
    progress(f"{name}: read", 0.0)
    trial = _read(session, trial_path)
    with naming(trial_path):
        shared = shared_inputs if shared_inputs is not None else shared_inputs_of(session, model_file)
        inputs = _trial_inputs(trial_path, shared, trial_hash=trial.source_hash)
        model_hash = inputs[str(model_file)]
        solve_key = json.dumps({"inputs": inputs, "cutoff": options.cutoff_hz, "mode": options.filter_mode,
                                "muscles": options.muscles, "belt": options.assign_plates_by_belt,
                                "threshold": options.threshold_n, "version": __version__,
                                "muscle_model": muscle_model_hash() if options.muscles else None,
                                "mass_properties": mass_properties_hash(model)}, sort_keys=True)
        cache = _cache_path(session, trial_path)
        treadmill = trial_on_treadmill(session, trial)
        grf = _plate_loads(trial, options, treadmill=treadmill)
        release_free_heap()   # after each stage of a long trial: its temporaries' pages (gaittool/heap.py)
        if grf is not None:
            check_vertical_force(grf.force[..., 2], trial.source, plate_names=grf.plate_names, mass=model.body_mass)
        cached = None if force else _load_cache(cache, solve_key, trial)
        if cached is not None:
            kin, dyn, mus = cached
        else:
            kin, dyn, mus = _solve_arrays(model, trial, grf, options, lambda stage, f: progress(f"{name}: {stage}", f))
            _save_cache(cache, solve_key, kin, dyn, mus)
        release_free_heap()
        progress(f"{name}: events", 0.0)
        # cycle kinetics validity comes from the clean plate contacts of each stance (gait/parameters)
        gait = analyse_gait(trial, grf=grf, kinematics=kin, use_file_events=options.use_file_events,
                            threshold_n=options.threshold_n, treadmill=treadmill)
        results = _trial_results(session, model, model_file, model_hash, trial, name, inputs, options,
                                 kin, grf, dyn, mus, gait)
        release_free_heap()
    from gaittool.results.store import write_results
    with output_errors(session.out_dir):
        path = write_results(session.out_dir, results)
    progress(f"{name}: done", 1.0)
    return TrialOutputs(trial, kin, grf, dyn, mus, gait, results, path)


def shared_inputs_of(session: Session, model_file: Path) -> dict[str, str]:
    """Path -> SHA-256 of what every walking trial's results depend on beside the trial itself: the
    model file and session.toml. Taken once per run, not once per trial."""
    inputs = {str(model_file): file_hash(model_file)}
    toml = session.folder / "session.toml"
    if toml.is_file():
        inputs[str(toml)] = file_hash(toml)
    return inputs


def _trial_inputs(trial_path: Path, shared: dict[str, str], *, trial_hash: str = "") -> dict[str, str]:
    """Path -> SHA-256 of what a trial's results depend on: the trial, then the model file and
    session.toml (:func:`shared_inputs_of`)."""
    return {str(trial_path): trial_hash or file_hash(trial_path), **shared}


def trial_on_treadmill(session: Session, trial: Trial) -> bool:
    """Whether a trial is on a treadmill: session.toml ``[treadmill] enabled`` where it says, else
    :func:`gaittool.gait.parameters.is_treadmill` (belt speeds, or a pelvis that stays put while the
    heels move). Decided once per trial: the plate assignment and the gait analysis both take it."""
    from gaittool.gait.parameters import is_treadmill

    if session.config.treadmill.enabled is not None:
        return bool(session.config.treadmill.enabled)
    return is_treadmill(trial.markers, rate_hz=trial.rate, belt_speeds=trial.belt_speeds)


def _plate_loads(trial: Trial, options: SolveOptions, *, treadmill: bool) -> GroundReactions | None:
    """The trial's ground reactions, or None without plates. On a split-belt treadmill each belt's
    outline spans the walking area of both feet, so the marker-based two-feet / off-edge checks
    would flag every contact: there the plates are assigned by belt alone."""
    from gaittool.dynamics.forceplates import ground_reactions

    if not trial.force_plates:
        return None
    by_belt = options.assign_plates_by_belt and treadmill
    return ground_reactions(trial, foot_points=None if by_belt else _foot_points(trial),
                            cutoff_hz=options.cutoff_hz, threshold_n=options.threshold_n,
                            filter_mode=options.filter_mode, assign_by_belt=by_belt)


def _solve_arrays(model: Model, trial: Trial, grf: GroundReactions | None, options: SolveOptions,
                  progress: Progress) -> tuple[Kinematics, Dynamics | None, MuscleResult | None]:
    """IK + filter, then (with plates) inverse dynamics and (if asked) muscle forces."""
    from gaittool.dynamics.forceplates import foot_wrenches
    from gaittool.dynamics.inverse import inverse_dynamics
    from gaittool.kinematics.solve import compute_kinematics

    kin = compute_kinematics(model, trial, cutoff_hz=options.cutoff_hz, filter_mode=options.filter_mode,
                             progress=lambda f: progress("kinematics", f))
    release_free_heap()
    if grf is None:
        return kin, None, None
    progress("dynamics", 0.0)
    loads, valid = foot_wrenches(grf)
    dyn = inverse_dynamics(model, kin.q, kin.qd, kin.qdd, foot_loads=loads, kinetics_valid=valid)
    release_free_heap()
    if not options.muscles:
        return kin, dyn, None
    from gaittool.muscles.optimize import solve_muscles
    from gaittool.muscles.polynomial import load_muscle_model, model_scale
    progress("muscles", 0.0)
    mus = solve_muscles(load_muscle_model(scale=model_scale(model)), kin.q, dyn.tau,
                        progress=lambda done, total: progress("muscles", done / max(total, 1)))
    return kin, dyn, mus


def _trial_results(session, model, model_file, model_hash, trial, name, inputs, options,
                   kin, grf, dyn, mus, gait) -> TrialResults:
    """Channels, sidecar and header of one trial's results."""
    from gaittool.dynamics.residuals import measured_frames, pelvis_residuals
    from gaittool.gait.parameters import foot_progression
    from gaittool.gait.stability import stability_parameters
    from gaittool.results.channels import build_channels
    from gaittool.results.store import jsonable, make_sidecar, make_trial_results

    balance = _stability(model, trial, kin, gait)
    gait = replace(gait, parameters={**gait.parameters, **stability_parameters(balance, list(gait.cycles))})
    channels = build_channels(kinematics=kin, dynamics=dyn, muscles=mus, grf=grf, gait=gait,
                              mass=model.body_mass, belt_speeds=trial.belt_speeds or None,
                              foot_progression=foot_progression(trial.markers), stability=balance)
    subject = {k: v for k, v in model.subject.items() if isinstance(v, (int, float, str))}
    sidecar = make_sidecar(subject=subject, inputs=inputs, options=_result_options(model, options),
                           model_file=str(model_file), model_sha256=model_hash, gait=gait, kinematics=kin,
                           dynamics=dyn, muscles=mus)
    measured = None if dyn is None else pelvis_residuals(dyn.tau, dyn.mass, measured_frames(kin.time, gait.cycles))
    sidecar["quality"] = replace(sidecar["quality"], calibration_warnings=tuple(model.calibration.get("warnings", [])),
                                 pelvis_residuals_measured_frames=measured,
                                 muscle_solver_paths=None if mus is None else dict(mus.solver_paths))
    sidecar["per_cycle"] = jsonable(gait.per_cycle)
    sidecar["stability"] = {"leg_length_m": balance.leg_length, "omega0_per_s": balance.omega0,
                            "belt_frame": bool(trial.belt_speeds), "per_cycle": balance.per_cycle}
    speed = gait.parameters.get("walking_speed", {}).get("", [None])[0]
    header = {"patient": {k: session.subject.get(k) for k in ("name", "id", "birth_date") if session.subject.get(k)},
              "trial": {"name": name, "file": Path(trial.source).name, "session": session.folder.name},
              "walking_velocity": speed}
    return make_trial_results(name, header, channels, sidecar)


def _stability(model: Model, trial: Trial, kin: Kinematics, gait: GaitAnalysis):
    """CoM, XCoM, margins of stability and toe clearance (gait/stability.py); on a treadmill the CoM
    velocity is taken in the frame of the belts (their mean speed)."""
    from gaittool.gait.stability import stability

    belts = [np.asarray(v, float) for v in (trial.belt_speeds or {}).values()]
    belt = np.mean(belts, axis=0) if belts else None
    return stability(model, kin.q, rate_hz=kin.rate, cycles=list(gait.cycles), belt_speed=belt)


def _result_options(model: Model, options: SolveOptions) -> dict:
    """The options a trial's results depend on, as recorded in (and compared against) provenance."""
    opts = options.as_dict()
    opts["hip_method"] = model.calibration.get("methods", {}).get("hip")
    opts["medial_markers"] = model.calibration.get("medial_markers")
    return opts


def solve_session(session: Session | str | Path, *, force: bool = False, options: SolveOptions | None = None,
                  trials: list[Path] | None = None, progress: Progress = _noop) -> list[TrialOutputs]:
    """Calibrate (if stale) and solve every walking trial of a session."""
    session = session if isinstance(session, Session) else load_session(session)
    model, mfile, _ = calibrate_session(session, force=force, progress=progress)
    options = options or session_options(session)
    todo = trials or list(session.walking)
    if not todo:
        raise InputError(session.folder, "has no walking trial", "add one or name it in session.toml [trials] walking")
    shared = shared_inputs_of(session, mfile)
    return [solve_trial(session, model, mfile, Path(p), options=options, force=force, progress=progress,
                        shared_inputs=shared) for p in todo]


def results_paths(session: Session) -> list[Path]:
    """The .mox files of the session's walking trials (existing or not)."""
    return [session.out_dir / f"{Path(p).stem}.mox" for p in session.walking]


def trials_up_to_date(session: Session, options: SolveOptions, trials=None) -> dict[Path, bool]:
    """For each walking trial (or each of ``trials``), whether its results exist and were made from the
    current inputs and options. The model file and the session's hashes are read once for all of them."""
    from gaittool.model.modelfile import load_model
    from gaittool.results.store import is_stale

    todo = [Path(p) for p in (session.walking if trials is None else trials)]
    mfile = model_path(session)
    try:
        model = load_model(mfile) if mfile.is_file() else None
    except InputError:
        model = None
    if model is None or model.calibration.get("inputs") != _calibration_inputs(session):
        return {p: False for p in todo}
    shared = shared_inputs_of(session, mfile)
    opts = _result_options(model, options)

    def current(p: Path) -> bool:
        mox = session.out_dir / f"{p.stem}.mox"
        try:
            return mox.is_file() and not is_stale(mox, inputs=_trial_inputs(p, shared), options=opts)
        except InputError:
            return False

    return {p: current(p) for p in todo}


def trial_is_up_to_date(session: Session, trial_path: Path, options: SolveOptions) -> bool:
    """Whether a trial's results exist and were made from the current inputs and options."""
    return trials_up_to_date(session, options, [trial_path])[Path(trial_path)]


def default_report_path(session: Session) -> Path:
    """``SESSION/gaittool/<who>_<session folder>_report.pdf``, <who> the subject's id, else name, else the
    folder holding the session: two patients' ``v1`` sessions never give two ``v1_report.pdf``."""
    who = str(session.subject.get("id") or session.subject.get("name") or session.folder.parent.name or "")
    parts = [p for p in dict.fromkeys((who, session.folder.name)) if p]
    return session.out_dir / f"{_safe_name('_'.join(parts))}_report.pdf"


def _report_stamp(session: Session, template: str, normative: str | Path | None) -> dict:
    """What a session's default report is made from: template, normative data, results files, version.

    The results files' hashes cover the trials, the model and session.toml (their provenance holds
    those hashes), so an equal stamp means an unchanged report."""
    def source(x):
        p = Path(x) if x is not None else None
        return {"name": str(x) if x is not None else None,
                "sha256": file_hash(p) if p is not None and p.is_file() else None}

    from gaittool.results.store import result_paths

    files = [f for m in results_paths(session) for f in result_paths(m)]
    return {"template": source(template), "normative": source(normative), "gaittool_version": __version__,
            "results": {f.name: file_hash(f) if f.is_file() else None for f in files}}


def _stamp_path(pdf: Path) -> Path:
    return pdf.with_suffix(".json")


def session_is_up_to_date(session_dir: Session | str | Path, *, template: str = "clinical",
                          normative: str | Path | None = None) -> bool:
    """Whether the session's default report exists and was made from the current stages, template and normative data."""
    try:
        session = session_dir if isinstance(session_dir, Session) else load_session(session_dir)
    except GaitError:
        return False
    pdf = default_report_path(session)
    if not pdf.is_file() or not session.walking:
        return False
    if not all(trials_up_to_date(session, session_options(session)).values()):
        return False
    return _report_is_current(session, pdf, template, normative)


def _report_is_current(session: Session, pdf: Path, template: str, normative) -> bool:
    try:
        stored = json.loads(_stamp_path(pdf).read_text())
    except (OSError, ValueError):
        return False
    return pdf.is_file() and stored == _report_stamp(session, template, normative)


def report_session(session_dir: Session | str | Path, *, out_pdf: str | Path | None = None, template: str = "clinical",
                   normative: str | Path | None = None, force: bool = False, progress: Progress = _noop) -> Path:
    """Run every out-of-date stage of a session and write its PDF report."""
    from gaittool.results.store import read_results

    session = session_dir if isinstance(session_dir, Session) else load_session(session_dir)
    options = session_options(session)
    model, mfile, _ = calibrate_session(session, force=force, progress=progress)
    current = {} if force else trials_up_to_date(session, options)
    shared = shared_inputs_of(session, mfile)
    results = []
    for p in session.walking:
        if current.get(Path(p)):
            results.append(read_results(session.out_dir / f"{Path(p).stem}.mox"))
        else:
            results.append(solve_trial(session, model, mfile, Path(p), options=options, force=force,
                                       progress=progress, shared_inputs=shared).results)
            release_free_heap()   # the trial's arrays, kept only as its results
    if not results:
        raise InputError(session.folder, "has no walking trial", "add one or name it in session.toml [trials] walking")
    progress("report", 0.0)
    # imported here, not at the start: matplotlib and reportlab (~40 MiB) stay out of the solve's peak
    from gaittool.report.pdf import ReportSession, write_report
    from gaittool.report.template import load_template

    tpl = load_template(template)
    from gaittool.gait.normative_import import resolve_normative
    norm = resolve_normative(normative)  # None: the shipped default set; "none": no normative data
    info = ReportSession(
        name=session.folder.name, folder=str(session.folder), subject=dict(session.subject),
        model={"hip_method": model.calibration.get("methods", {}).get("hip"),
               "medial_markers": model.calibration.get("medial_markers"),
               "methods": model.calibration.get("methods", {}),
               "filter": f"{options.cutoff_hz:g} Hz {options.filter_mode} Butterworth (2nd order)",
               "warnings": model.calibration.get("warnings", []),
               "trial roles": model.calibration.get("session_notes", [])},
        conflicts=tuple(session.conflicts))
    out = Path(out_pdf) if out_pdf else default_report_path(session)
    if out_pdf is None and not force and _report_is_current(session, out, template, normative):
        progress("report up to date", 1.0)  # nothing changed: the PDF is left as it is
        return out
    with output_errors(out):
        path = write_report(results, session=info, template=tpl, normative=norm, out_pdf=out)
    if out_pdf is None:
        from gaittool.io.atomic import atomic_write_text
        atomic_write_text(_stamp_path(out), json.dumps(_report_stamp(session, template, normative), indent=1))
    progress("report", 1.0)
    return path
