"""Sessions: a folder of trials plus an optional ``session.toml``, parsed into frozen dataclasses.

A session folder holds one static trial, optional functional hip/knee trials,
walking trials and ``session.toml``::

    [subject]                 # SI units: kg, m
    mass = 72.0
    height = 1.78
    sex = "male"
    left_knee_width = 0.105
    [trials]
    static = "static.c3d"
    walking = ["walk01.c3d", "walk02.c3d"]
    [treadmill]
    belt_speed = 0.49         # m/s, where the files carry no belt speed
    [frame]
    vertical = "y"            # override the detected up axis (file axes)
    [labels]
    "Jo:KNEE_L" = "LLEK"      # file label -> HBM-Gait name

Every section and key is optional. An unknown key is an InputError naming the
closest valid key. Trials not named in ``[trials]`` are found by name (static/cal
-> static; hip/star -> functional hip; knee -> functional knee; walk/gait -> walking), and where
the names leave it open (``FunctionalStatic.c3d``, ``Movement_trial.c3d`` with no static by name)
by their content (:mod:`gaittool.io.roles`); :attr:`Session.notes` says which file was taken as
what by content and which files were left out, and why.
Subject values the toml leaves out are filled from the static trial's file
(C3D PROCESSING parameters); where both give a value and they differ by more
than 1 %, the toml wins and :attr:`Session.conflicts` says so. A height or mass neither gives is
estimated from the static trial (:func:`estimate_subject`), with a warning in :attr:`Session.warnings`.
"""
from __future__ import annotations

import difflib
import os
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

from gaittool.errors import InputError
from gaittool.io.labels import stand_in_warnings
from gaittool.io.trial import Trial
from gaittool.signal.butterworth import MAX_CUTOFF_HZ

SESSION_FILE = "session.toml"
OUTPUT_DIR = "gaittool"
TRIAL_SUFFIXES = (".c3d", ".trc", ".txt", ".tsv")


@dataclass(frozen=True)
class SubjectConfig:
    """``[subject]``: the subject's measurements, SI units."""

    mass: float | None = None
    """Body mass, kg (0 < mass < 500)."""
    height: float | None = None
    """Standing height, m (0.3 to 3)."""
    sex: str | None = None
    """``"male"`` or ``"female"`` (selects the de Leva 1996 segment table)."""
    left_knee_width: float | None = None
    """Knee width between the femoral epicondyles, m."""
    right_knee_width: float | None = None
    """Knee width between the femoral epicondyles, m."""
    left_ankle_width: float | None = None
    """Ankle width between the malleoli, m."""
    right_ankle_width: float | None = None
    """Ankle width between the malleoli, m."""
    marker_diameter: float | None = None
    """Marker diameter, m (e.g. 0.014)."""
    name: str | None = None
    """Subject name, for reports."""
    id: str | None = None
    """Subject or patient identifier."""
    birth_date: str | None = None
    """Birth date (ISO 8601, ``"1990-05-17"``)."""


@dataclass(frozen=True)
class TrialsConfig:
    """``[trials]``: which file plays which role (paths relative to the session folder)."""

    static: str | None = None
    """The static (calibration) trial."""
    functional_hip_left: str | None = None
    """Functional hip trial (star arc / circumduction) of the left leg."""
    functional_hip_right: str | None = None
    """Functional hip trial of the right leg."""
    functional_knee_left: str | None = None
    """Functional knee trial (flexion-extension) of the left leg."""
    functional_knee_right: str | None = None
    """Functional knee trial of the right leg."""
    walking: tuple[str, ...] = ()
    """Walking trials, in order."""


@dataclass(frozen=True)
class TreadmillConfig:
    """``[treadmill]``: instrumented-treadmill settings."""

    enabled: bool | None = None
    """True for treadmill walking; None: decide from the data (belt speeds, pelvis displacement)."""
    assign_plates_by_belt: bool = True
    """Assign the left belt's plate to the left foot and the right belt's to the right."""
    belt_speed: float | None = None
    """Belt speed, m/s, for trials whose files carry none (e.g. the Fukuchi 2018 C3Ds); a trial's
    own belt-speed channels win. Setting it marks the walking trials as treadmill trials."""


@dataclass(frozen=True)
class FilterConfig:
    """``[filter]``: low-pass filter of kinematics and force-plate data."""

    cutoff_hz: float = 6.0
    """Butterworth cut-off frequency, Hz."""
    mode: str = "zero-lag"
    """``"zero-lag"`` (forward-backward, offline default) or ``"state-variable"`` (real-time faithful)."""


@dataclass(frozen=True)
class FrameConfig:
    """``[frame]``: overrides of the detected lab frame (file axes: ``"x"``, ``"-y"`` ...)."""

    vertical: str | None = None
    """The file's up axis."""
    forward: str | None = None
    """The file's direction of progression."""


@dataclass(frozen=True)
class OptionsConfig:
    """``[options]``: model and pipeline choices."""

    hip_method: str = "harrington"
    """Hip joint centre: ``"harrington"`` (Harrington 2007 regression) or ``"functional"`` (sphere fit)."""
    muscles: bool = True
    """Estimate muscle forces (static optimisation)."""
    angle_convention: str = "hbm"
    """Knee and ankle centres: ``"hbm"`` (manual §4) or ``"pig"`` (Plug-in Gait's chord construction with
    the thigh and shank markers, to compare levels with Plug-in Gait outputs and norms; docs/validity.md)."""


@dataclass(frozen=True)
class SessionConfig:
    """The whole ``session.toml``."""

    subject: SubjectConfig = field(default_factory=SubjectConfig)
    """``[subject]``."""
    trials: TrialsConfig = field(default_factory=TrialsConfig)
    """``[trials]``."""
    treadmill: TreadmillConfig = field(default_factory=TreadmillConfig)
    """``[treadmill]``."""
    filter: FilterConfig = field(default_factory=FilterConfig)
    """``[filter]``."""
    frame: FrameConfig = field(default_factory=FrameConfig)
    """``[frame]``."""
    labels: dict[str, str] = field(default_factory=dict)
    """``[labels]``: file label -> HBM-Gait marker name."""
    segments: dict[str, str] = field(default_factory=dict)
    """``[segments]``: tracking marker (beyond the HBM set) -> the segment it is on
    (Pelvis, Thorax, RFemur, LFemur, RShank, LShank, RFoot, LFoot); unlisted extra markers
    are assigned from the static pose."""
    options: OptionsConfig = field(default_factory=OptionsConfig)
    """``[options]``."""


_SECTIONS = {"subject": SubjectConfig, "trials": TrialsConfig, "treadmill": TreadmillConfig,
             "filter": FilterConfig, "frame": FrameConfig, "options": OptionsConfig}
_RANGES = {"mass": (0.0, 500.0, "kg"), "height": (0.3, 3.0, "m"), "left_knee_width": (0.0, 0.4, "m"),
           "right_knee_width": (0.0, 0.4, "m"), "left_ankle_width": (0.0, 0.3, "m"),
           "right_ankle_width": (0.0, 0.3, "m"), "marker_diameter": (0.0, 0.05, "m"),
           "belt_speed": (0.0, 10.0, "m/s"), "cutoff_hz": (0.0, MAX_CUTOFF_HZ, "Hz")}
_CHOICES = {"sex": ("male", "female"), "mode": ("zero-lag", "state-variable"),
            "hip_method": ("harrington", "functional"), "angle_convention": ("hbm", "pig")}


def _unknown(path, where: str, key: str, valid) -> InputError:
    close = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    hint = f"did you mean {close[0]!r}" if close else "valid keys are " + ", ".join(valid)
    return InputError(path, f"has an unknown key {key!r} in {where}", hint)


def _check_value(path, section: str, key: str, value, typ):
    where = f"[{section}] {key}"
    if key in _RANGES and value is not None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(path, f"has {where} = {value!r}, not a number", f"write {key} as a number in {_RANGES[key][2]}")
        lo, hi, unit = _RANGES[key]
        if not lo < value <= hi:
            if key == "cutoff_hz":  # the filter's own limit (manual §5.1), so the TOML check and the filter agree
                raise InputError(path, f"has {where} = {value}, outside the (0, {hi:g}] Hz the HBM filter allows",
                                 f"choose a cutoff of at most {hi:g} Hz (6 Hz is the gait default)")
            raise InputError(path, f"has {where} = {value}, outside the plausible range ({lo}, {hi}] {unit}",
                             f"give {key} in {unit}" + (" (SI units, not mm or cm)" if unit == "m" else ""))
        return float(value)
    if section == "frame":
        from gaittool.io.frame import parse_axis

        if not isinstance(value, str):
            raise InputError(path, f"has {where} = {value!r}, not an axis name", f'write {key} = "y" or "-x"')
        parse_axis(value, source=f"{path} [frame] {key}")
        return value.strip().lower()
    if key in _CHOICES:
        value = value.strip().lower() if isinstance(value, str) else value
        if value not in _CHOICES[key]:
            raise InputError(path, f"has {where} = {value!r}", "use one of " + ", ".join(repr(c) for c in _CHOICES[key]))
        return value
    if key == "walking":
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise InputError(path, f"has {where} that is not a list of file names", 'write walking = ["walk1.c3d", ...]')
        return tuple(value)
    if typ in ("bool", "bool | None"):
        if not isinstance(value, bool):
            raise InputError(path, f"has {where} = {value!r}, not true or false", f"write {key} = true or false")
        return value
    if typ == "str | None" and not isinstance(value, str):
        if key in ("id", "birth_date") and (isinstance(value, int) or hasattr(value, "isoformat")):
            return str(value)  # TOML dates and numeric ids
        raise InputError(path, f"has {where} = {value!r}, not a string", f'write {key} = "..."')
    return value


def parse_session_toml(path: str | Path) -> SessionConfig:
    """Parse a ``session.toml`` into a :class:`SessionConfig` (validated, SI units).

    Raises
    ------
    InputError
        TOML syntax errors, unknown sections or keys (naming the closest valid one),
        values of the wrong type, implausible values (mass <= 0, height > 3 m ...).
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"is not valid TOML ({exc})", "fix the syntax (key = value, [section])") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start})",
                         "save it as UTF-8 in your editor") from None
    except OSError as exc:
        raise InputError(path, f"cannot be read ({exc.strerror})", "check the file and its permissions") from None
    parts: dict = {}
    for section, body in raw.items():
        if section == "labels":
            if not isinstance(body, dict) or not all(isinstance(v, str) for v in body.values()):
                raise InputError(path, "has a [labels] table whose values are not marker names",
                                 'write "FILE_LABEL" = "HBM_NAME" lines under [labels]')
            parts["labels"] = {str(k): v for k, v in body.items()}
            continue
        if section == "segments":
            from gaittool.dofs import SEGMENT_NAMES
            if not isinstance(body, dict):
                raise InputError(path, "has segments = ... instead of a [segments] table",
                                 'write "MARKER" = "SEGMENT" lines under [segments]')
            for marker, seg in body.items():
                if seg not in SEGMENT_NAMES or seg == "Abdomen":
                    close = difflib.get_close_matches(str(seg), SEGMENT_NAMES, n=1)
                    raise InputError(path, f"puts marker {marker} on the unknown segment {seg!r}",
                                     f"use {close[0]!r}" if close else
                                     "use one of Pelvis, Thorax, RFemur, LFemur, RShank, LShank, RFoot, LFoot")
            parts["segments"] = {str(k): str(v) for k, v in body.items()}
            continue
        if section not in _SECTIONS:
            raise _unknown(path, "the top level", section, list(_SECTIONS) + ["labels", "segments"])
        if not isinstance(body, dict):
            raise InputError(path, f"has {section} = ... instead of a [{section}] table", f"write [{section}] on its own line")
        cls = _SECTIONS[section]
        valid = {f.name: f.type for f in fields(cls)}
        kwargs = {}
        for key, value in body.items():
            if key not in valid:
                raise _unknown(path, f"[{section}]", key, list(valid))
            kwargs[key] = _check_value(path, section, key, value, str(valid[key]))
        parts[section] = cls(**kwargs)
    return SessionConfig(**parts)


@dataclass(frozen=True)
class Session:
    """A session folder: its configuration, its trial files by role, the subject and any conflicts."""

    folder: Path
    """The session folder."""
    config: SessionConfig
    """session.toml (defaults where it is absent)."""
    static: Path | None = None
    """The static trial."""
    functional_hip_left: Path | None = None
    """Functional hip trial of the left leg."""
    functional_hip_right: Path | None = None
    """Functional hip trial of the right leg."""
    functional_knee_left: Path | None = None
    """Functional knee trial of the left leg."""
    functional_knee_right: Path | None = None
    """Functional knee trial of the right leg."""
    walking: tuple[Path, ...] = ()
    """Walking trials."""
    subject: dict = field(default_factory=dict)
    """Subject parameters: session.toml, filled from the static trial's file (SI units)."""
    conflicts: list[str] = field(default_factory=list)
    """Subject values on which session.toml and the static trial disagree (session.toml used)."""
    out_dir: Path = Path(".")
    """Where outputs go: ``SESSION/gaittool/``."""
    notes: list[str] = field(default_factory=list)
    """How the trials were found: each file taken by its content, each file left out and why."""
    warnings: list[str] = field(default_factory=list)
    """Subject values that were estimated, not given (height from the static markers, mass from the
    plates), and stand-in markers; they go into the model's calibration warnings and the report."""
    estimates: dict = field(default_factory=dict)
    """Estimated subject values: ``{key: {"value": ..., "method": ...}}``."""
    static_trial: Trial | None = field(default=None, repr=False, compare=False)
    """The static trial as read to fill in the subject (session labels and frame, the file's belt
    speed only): read once per run, calibration uses the same read."""

    @property
    def trials(self) -> tuple[Path, ...]:
        """Every trial file of the session, static first."""
        seen: list[Path] = []
        for p in (self.static, self.functional_hip_left, self.functional_hip_right,
                  self.functional_knee_left, self.functional_knee_right, *self.walking):
            if p is not None and p not in seen:
                seen.append(p)
        return tuple(seen)


def is_record_module(p: Path) -> bool:
    """Whether a text file is a D-Flow record-module export (``Time LeftBeltSpeed RightBeltSpeed``)."""
    if "record-module" in p.name:
        return True
    try:
        with open(p, "r", encoding="utf-8", errors="replace") as fh:
            head = fh.readline().lower()
    except OSError:
        return False
    return "beltspeed" in head.replace(" ", "") and "timestamp" not in head


def _is_trial_file(p: Path) -> tuple[bool, str]:
    """Whether a file is a trial, and why not when it looks like one but is not."""
    suffix = p.suffix.lower()
    if suffix not in TRIAL_SUFFIXES or p.name.startswith("."):
        return False, ""
    if suffix in (".txt", ".tsv"):
        if is_record_module(p):
            return False, "a D-Flow record-module file (belt speeds and events, no markers)"
        with open(p, "r", encoding="utf-8", errors="replace") as fh:
            if "timestamp" not in fh.readline().lower():
                return False, "a text file without a D-Flow TimeStamp column"
    return True, ""


def _abs(p: Path) -> Path:
    """Absolute path that keeps a symbolic link's own name (its name says what the trial is)."""
    return Path(os.path.abspath(p))


_ROLE_KEYS = {"hip": "functional_hip", "knee": "functional_knee"}


def discover_trials(folder: Path, trials: TrialsConfig, *, source=None, config: "SessionConfig | None" = None,
                    notes: list | None = None) -> dict:
    """Trial files by role: those named in ``[trials]`` (must exist), the rest by name, then by content.

    A file whose name points to one role (:func:`gaittool.io.roles.name_roles`) takes it; where no
    static trial is known by name, files with ambiguous or role-less names are read and classified
    by their motion (:func:`gaittool.io.roles.motion_role`). ``notes`` (if given) collects one
    sentence per file taken by content and per file left out, with the reason.
    """
    from gaittool.io.roles import name_roles, name_side

    notes = notes if notes is not None else []
    roles: dict = {"static": None, "functional_hip_left": None, "functional_hip_right": None,
                   "functional_knee_left": None, "functional_knee_right": None, "walking": ()}
    named: set[Path] = set()
    for f in fields(TrialsConfig):
        value = getattr(trials, f.name)
        items = value if isinstance(value, tuple) else (value,) if value else ()
        paths = []
        for item in items:
            p = _abs(folder / item)
            if not p.is_file():
                raise InputError(source or folder, f"names the {f.name} trial {item!r}, which is not in {folder}",
                                 "correct the file name in [trials]")
            paths.append(p)
            named.add(p)
        if paths:
            roles[f.name] = tuple(paths) if f.name == "walking" else paths[0]
    files = []
    for entry in sorted(folder.iterdir()):
        p = _abs(entry)
        if p.suffix.lower() not in TRIAL_SUFFIXES or p.name.startswith("."):
            continue
        if p.is_symlink() and not p.exists():
            notes.append(f"{p.name} left out: a symbolic link to {os.readlink(p)}, which does not exist")
            continue
        if not p.is_file() or p in named:
            continue
        ok, why = _is_trial_file(p)
        if ok:
            files.append(p)
        elif why:
            notes.append(f"{p.name} left out: {why}")
    by_name: dict[Path, str] = {}
    ambiguous: list[Path] = []
    roleless: list[Path] = []
    for p in files:
        r = name_roles(p.stem)
        if r & {"hip", "knee"}:
            r.discard("functional")
        if len(r) == 1 and r != {"functional"}:
            by_name[p] = r.pop()
        elif r:
            ambiguous.append(p)
        else:
            by_name[p] = "walking"     # no role word: walking, unless the content says otherwise
            roleless.append(p)
    static_known = roles["static"] is not None or "static" in by_name.values()
    sides: dict[Path, str] = {}
    to_read = ambiguous + ([] if static_known else roleless)
    if to_read:
        content = _roles_by_content(to_read, config, notes)
        for p, (role, side) in content.items():
            by_name[p], sides[p] = role, side
    walking = list(roles["walking"])
    for p in files:
        role = by_name.get(p, "")
        if role == "static":
            if roles["static"] is None:
                roles["static"] = p
            else:
                notes.append(f"{p.name} left out: a second static trial ({Path(roles['static']).name} is used); "
                             "name the one to use in session.toml [trials] static")
            continue
        if role in ("hip", "knee"):
            side = sides.get(p) or name_side(p.stem)
            taken = False
            for s, key in (("L", f"{_ROLE_KEYS[role]}_left"), ("R", f"{_ROLE_KEYS[role]}_right")):
                if side in (s, "") and roles[key] is None:
                    roles[key] = p
                    taken = True
            if not taken:
                notes.append(f"{p.name} left out: a second functional {role} trial of the same side; "
                             f"name the one to use in session.toml [trials]")
            continue
        if role == "unreadable":
            continue
        if role == "":
            notes.append(f"{p.name} left out: neither its name nor its motion says what it is; "
                         "name it in session.toml [trials]")
            continue
        if not trials.walking:
            walking.append(p)
        else:
            notes.append(f"{p.name} left out: session.toml [trials] walking lists the walking trials")
    roles["walking"] = tuple(walking)
    return roles


def _roles_by_content(paths: list[Path], config: "SessionConfig | None", notes: list) -> dict:
    """Roles of trials whose names do not say, from their motion (one note per file)."""
    from gaittool.io.read import read_trial
    from gaittool.io.roles import motion_role, motion_summary

    c = config or SessionConfig()
    out: dict = {}
    for p in paths:
        try:
            t = read_trial(p, label_map=c.labels or None, vertical=c.frame.vertical, forward=c.frame.forward)
        except InputError as exc:
            notes.append(f"{p.name} left out: it could not be read ({exc.problem})")
            out[p] = ("unreadable", "")
            continue
        m = motion_summary(t)
        role, side = motion_role(m)
        out[p] = (role, side)
        what = {"static": "the static trial", "walking": "a walking trial", "hip": f"the {side} functional hip trial",
                "knee": f"the {side} functional knee trial", "": ""}[role]
        if role:
            notes.append(f"{p.name} taken as {what} by its content ({m.describe()})")
    return out


def load_session(path: str | Path, *, ignore_toml: bool = False) -> Session:
    """Load a session from its folder (or its session.toml): configuration, trial files, subject.

    Parameters
    ----------
    path : str or Path
        The session folder, or its ``session.toml``.
    ignore_toml : bool
        Discover everything from the files alone, as if there were no session.toml (``gaittool init``).

    Returns
    -------
    Session

    Raises
    ------
    InputError
        Missing folder, invalid session.toml, named trials that do not exist, or an unreadable static trial.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(path, "does not exist", "give a session folder or its session.toml")
    folder = path.parent if path.is_file() else path
    toml = path if path.is_file() else folder / SESSION_FILE
    use_toml = toml.is_file() and not ignore_toml
    config = parse_session_toml(toml) if use_toml else SessionConfig()
    notes: list[str] = []
    roles = discover_trials(folder, config.trials, source=toml if use_toml else folder, config=config,
                            notes=notes)
    subject = {k: v for k, v in vars(config.subject).items() if v is not None}
    conflicts: list[str] = []
    warns: list[str] = []
    estimates: dict = {}
    static = None
    if roles["static"] is not None:
        from gaittool.io.read import read_trial

        static = read_trial(roles["static"], label_map=config.labels or None, vertical=config.frame.vertical,
                            forward=config.frame.forward)
        for key, value in static.subject.items():
            if key not in subject:
                subject[key] = value
            elif isinstance(value, float) and isinstance(subject[key], (int, float)):
                if abs(value - subject[key]) > 0.01 * abs(subject[key]):
                    conflicts.append(f"subject {key}: {SESSION_FILE} says {subject[key]:g}, "
                                     f"{roles['static'].name} says {value:g} ({SESSION_FILE} used)")
            elif str(value) != str(subject[key]):
                conflicts.append(f"subject {key}: {SESSION_FILE} says {subject[key]!r}, "
                                 f"{roles['static'].name} says {value!r} ({SESSION_FILE} used)")
        estimates = estimate_subject(static, subject)
        for key, e in estimates.items():
            subject[key] = e["value"]
            warns.append(e["warning"])
        warns.extend(stand_in_warnings(static.original_labels))
    return Session(folder=folder.resolve(), config=config, subject=subject, conflicts=conflicts,
                   out_dir=(folder / OUTPUT_DIR).resolve(), notes=notes, warnings=warns, estimates=estimates,
                   static_trial=static, **roles)


def estimate_subject(static, subject: dict) -> dict:
    """Height and mass the session does not give, estimated from the static trial.

    Height from the static markers (:func:`gaittool.model.stature.estimate_stature`), mass from the
    plates the subject stands on (:func:`gaittool.dynamics.bodyweight.mass_from_plates`). Returns
    ``{key: {"value", "method", "warning"}}`` for each value estimated (none where given or not estimable).
    """
    out: dict = {}
    name = Path(static.source).name if static.source else "the static trial"
    if not subject.get("mass"):
        from gaittool.dynamics.bodyweight import mass_from_plates

        m = mass_from_plates(static)
        if m is not None:
            out["mass"] = {"value": round(m.mass, 2), "method": m.method,
                           "warning": f"body mass {m.mass:.1f} kg estimated {m.method} in {name}, not measured; "
                                      f"give [subject] mass in {SESSION_FILE}"}
    if not subject.get("height"):
        from gaittool.model.stature import estimate_stature

        h = estimate_stature(static, subject)
        if h is not None:
            out["height"] = {"value": round(h.height, 4), "method": h.method,
                             "warning": f"height {h.height:.3f} m estimated {h.method} in {name}, not measured; "
                                        f"give [subject] height in {SESSION_FILE}"}
    return out


def with_belt_speed(trial, config: SessionConfig):
    """The trial with ``[treadmill] belt_speed`` as its belt speed where the file carries none."""
    from dataclasses import replace

    import numpy as np

    v = config.treadmill.belt_speed
    if v is None or trial.belt_speeds:
        return trial
    return replace(trial, belt_speeds={"belt": np.full(trial.n_frames, float(v))})
