"""Muscle-tendon lengths and moment arms of the 43 gait2392 leg muscles as polynomials of the joint angles.

Length model (HBM-Gait manual §5.3, equation 8; van den Bogert et al. 2013):
``L(u) = sum_i c_i prod_j u_j^e_ij`` in the joint variables ``u`` that the muscle spans, total degree <= 4;
moment arms (equation 9, An et al. 1984) are its analytic derivatives. The coefficients were fitted to
OpenSim's gait2392 model (Delp et al. 2007, CC BY 3.0) by ``tools/fit_muscles.py`` and are read from
``data/gait2392_polynomials.json``; gaittool itself never needs OpenSim.

Internal variables ``u`` (rad) are clinical-like, one per muscle DOF of a leg (``MUSCLE_DOFS``):
hip flexion, hip adduction, hip internal rotation, knee flexion, ankle dorsiflexion, pronation, with
``u = sign * q + offset`` (sign -1, 1, 1, 1, -1, -1; offset pi/2 on the ankle only; docs/muscles.md).
The left leg uses the same polynomials in its own (mirrored) q, which has the same meaning by
construction of q (docs/conventions.md).

Axis convention: axis 0 is the frame T. q (T, 21) rad/m in DESIGN's DOF order; lengths (T, 43) m;
moment arms (T, 6, 43) m, i.e. N·m of generalised force on the 6 muscle DOFs per N of muscle tension,
``D = -dL/dq`` (virtual work: a tension F does work -F dL), so that ``tau = D @ F``.
NaN policy: a NaN in any of a leg's 6 muscle DOFs gives NaN lengths and moment arms for that leg's frame.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from gaittool.errors import InputError
from gaittool.dofs import MUSCLE_DOFS, N_DOF
from gaittool.model.skeleton import Model

#: The polynomial variables in order, with u = sign * q + offset (rad) from the side's MUSCLE_DOFS.
VARIABLES: tuple[str, ...] = (
    "HipFlexion", "HipAdduction", "HipInternalRotation", "KneeFlexion", "AnkleDorsiflexion", "Pronation",
)
Q_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, -1.0, -1.0])
Q_OFFSET = np.array([0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0])
SCALE_SEGMENTS: tuple[str, ...] = ("pelvis", "thigh", "shank", "foot")
MAX_DEGREE = 4
N_MUSCLES = 43
DEFAULT_PATH = resources.files("gaittool.muscles") / "data" / "gait2392_polynomials.json"
_CHUNK = 2048


def monomial_exponents(n_vars: int, max_degree: int = MAX_DEGREE) -> np.ndarray:
    """All exponent vectors of ``n_vars`` variables with total degree <= ``max_degree``.

    Returns
    -------
    (n_terms, n_vars) int64, graded order (constant first); n_terms = C(n_vars + max_degree, max_degree).
    """
    rows: list[tuple[int, ...]] = []

    def rec(prefix: tuple[int, ...], left: int, budget: int) -> None:
        if left == 0:
            rows.append(prefix)
            return
        for e in range(budget + 1):
            rec(prefix + (e,), left - 1, budget - e)

    rec((), n_vars, max_degree)
    out = np.array(rows, dtype=np.int64).reshape(len(rows), n_vars)
    return out[np.lexsort((*out.T[::-1], out.sum(axis=1)))]


def monomials(u: np.ndarray, exponents: np.ndarray, *, derivative: int | None = None) -> np.ndarray:
    """Values of the monomials prod_j u_j^e_j, or of their derivatives d/du_k, at every row of ``u``.

    Parameters
    ----------
    u : (T, n_vars) float64
    exponents : (n_terms, n_vars) int
    derivative : int or None
        Index k of the variable to differentiate by (equation 9), or None for the values (equation 8).

    Returns
    -------
    (T, n_terms) float64
    """
    u = np.asarray(u, dtype=float)
    exponents = np.asarray(exponents)
    return _products(_powers(u, int(exponents.max(initial=0))), exponents, derivative)


def _powers(u: np.ndarray, degree: int = MAX_DEGREE) -> np.ndarray:
    """(T, n_vars, degree + 1) table u_j^e."""
    return u[:, :, None] ** np.arange(degree + 1)


def _products(powers: np.ndarray, exponents: np.ndarray, derivative: int | None) -> np.ndarray:
    """Monomials (or their derivative by variable ``derivative``) from a power table."""
    out = np.ones((powers.shape[0], exponents.shape[0]))
    for j in range(powers.shape[1]):
        e = exponents[:, j]
        if j == derivative:
            out *= np.where(e > 0, e * powers[:, j, np.maximum(e - 1, 0)], 0.0)
        elif e.any():
            out *= powers[:, j, e]
    return out


def _derivatives(powers: np.ndarray, exponents: np.ndarray) -> list[np.ndarray]:
    """The monomials' derivatives by each variable k, (T, n_terms) each, from one gather per variable:
    d/du_k prod_j u_j^e_j = (prod_{j<k} P_j)(e_k u_k^(e_k - 1))(prod_{j>k} P_j) with P_j = u_j^e_j,
    the two partial products accumulated from either end. The factor e u^(e - 1) comes from one table
    of all exponents (0 for e = 0), and products with the empty partial product 1 are not formed."""
    n = powers.shape[1]
    slopes = np.zeros_like(powers)                      # e u^(e-1), e = 0..degree
    slopes[:, :, 1:] = powers[:, :, :-1] * np.arange(1, powers.shape[2])
    P = [powers[:, j, exponents[:, j]] for j in range(n)]
    before = [None, P[0]]                               # prod_{j<k} P_j; None stands for 1
    for j in range(1, n - 1):
        before.append(before[-1] * P[j])
    out = [None] * n
    after = None                                        # prod_{j>k} P_j
    for k in range(n - 1, -1, -1):
        factor = slopes[:, k, exponents[:, k]]
        if before[k] is not None and after is not None:
            out[k] = before[k] * after * factor
        elif before[k] is not None or after is not None:
            out[k] = (after if before[k] is None else before[k]) * factor
        else:
            out[k] = factor
        if k:
            after = P[k] if after is None else after * P[k]
    return out


@dataclass(frozen=True)
class MusclePolynomials:
    """The 43 right-leg gait2392 muscles compiled into flat term arrays (the left leg is the mirror).

    Attributes
    ----------
    names : tuple[str, ...]
        gait2392 names without the side suffix, in file order.
    spanned : tuple[tuple[str, ...], ...]
        Per muscle, the VARIABLES its length depends on.
    max_isometric_force, optimal_fiber_length, tendon_slack_length : (43,) float64, N, m, m
        gait2392's (generic, unscaled) muscle parameters.
    volume_weight : (43,) float64
        V_i = Fmax_i * Lopt_i normalised to mean 1 (manual §5.3: volume proportional to Fmax x fibre length).
    exponents : (n_mono, 6) int64
        The distinct monomials used by any muscle, as exponents of all six VARIABLES.
    coefficients : (n_mono, n_pieces) float64, m / rad^degree
        Coefficients of each polynomial piece (one column per piece; zero for monomials a piece does not use).
    piece_muscle : (n_pieces,) int64
        Muscle index of each piece.
    piece_domain : (n_pieces, 3) float64
        (variable index, lower, upper): the piece is used where lower <= u[variable] < upper;
        (-1, -inf, inf) for a muscle with a single piece.
    length_scale : (43,) float64
        Factor applied to lengths and moment arms (1 for the generic model; see :func:`load_muscle_model`).
    scale_weights : (43, 4) float64
        Per muscle, dL/ds_b / L of each SCALE_SEGMENTS body group b, measured in OpenSim; rows sum to 1.
    reference_segment_lengths : dict[str, float], m
        gait2392's pelvis, thigh, shank and foot lengths (definitions in the file and docs/muscles.md).
    fit_errors : dict[str, (43,) float64]
        Held-out RMS errors of the fit (m): ``length_rms``, ``moment_arm_rms`` (fit range),
        ``length_rms_gait``, ``moment_arm_rms_gait`` (gait range).
    metadata : dict
        The file's attribution, ranges, variable map and validation block.
    """

    names: tuple[str, ...]
    spanned: tuple[tuple[str, ...], ...]
    max_isometric_force: np.ndarray
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    volume_weight: np.ndarray
    exponents: np.ndarray
    coefficients: np.ndarray
    piece_muscle: np.ndarray
    piece_domain: np.ndarray
    length_scale: np.ndarray
    scale_weights: np.ndarray
    reference_segment_lengths: dict
    fit_errors: dict
    metadata: dict

    def __post_init__(self) -> None:
        n = len(self.names)
        for field in ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length",
                      "volume_weight", "length_scale"):
            if np.shape(getattr(self, field)) != (n,):
                raise InputError(None, f"MusclePolynomials.{field} has shape {np.shape(getattr(self, field))}, "
                                 f"expected ({n},)", "rebuild it with load_muscle_model")
        nm, npc = len(self.exponents), len(self.piece_muscle)
        if (np.shape(self.exponents) != (nm, len(VARIABLES)) or np.shape(self.coefficients) != (nm, npc)
                or np.shape(self.piece_domain) != (npc, 3)):
            raise InputError(None, "MusclePolynomials term arrays have inconsistent shapes",
                             "rebuild it with load_muscle_model")

    @property
    def n_muscles(self) -> int:
        """Number of muscles per leg (43)."""
        return len(self.names)


def _fail(path, problem: str):
    return InputError(path, problem, "restore gaittool/muscles/data/gait2392_polynomials.json from the "
                      "repository or regenerate it with tools/fit_muscles.py")


def _num(path, value, what: str, *, positive: bool = False) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise _fail(path, f"{what} is {value!r}, not a finite number")
    if positive and value <= 0:
        raise _fail(path, f"{what} is {value!r}, not positive")
    return float(value)


def _parse(path, doc: dict) -> MusclePolynomials:
    if not isinstance(doc, dict) or doc.get("format") != "gaittool-muscle-polynomials":
        raise _fail(path, "is not a gaittool muscle polynomial file (no 'format': 'gaittool-muscle-polynomials')")
    if tuple(doc.get("variables", {}).get("names", ())) != VARIABLES:
        raise _fail(path, f"lists variables {doc.get('variables', {}).get('names')!r}, expected {list(VARIABLES)}")
    muscles = doc.get("muscles")
    if not isinstance(muscles, list) or len(muscles) != N_MUSCLES:
        raise _fail(path, f"has {len(muscles) if isinstance(muscles, list) else 'no'} muscles, expected {N_MUSCLES}")
    ref = doc.get("reference_segment_lengths", {})
    ref_len = {seg: _num(path, ref.get(seg), f"reference_segment_lengths.{seg}", positive=True)
               for seg in SCALE_SEGMENTS}
    names, spanned, props, weights = [], [], [], []
    pieces_out: list[tuple[int, tuple[float, float, float], dict]] = []
    errors = {k: [] for k in ("length_rms", "moment_arm_rms", "length_rms_gait", "moment_arm_rms_gait")}
    for i, m in enumerate(muscles):
        if not isinstance(m, dict) or not isinstance(m.get("name"), str):
            raise _fail(path, f"muscle {i} has no name")
        name = m["name"]
        dofs = tuple(m.get("dofs", ()))
        if not dofs or any(d not in VARIABLES for d in dofs) or len(set(dofs)) != len(dofs):
            raise _fail(path, f"muscle {name} spans unknown or repeated variables {list(dofs)}")
        cols = [VARIABLES.index(d) for d in dofs]
        props.append([_num(path, m.get(k), f"{name}.{k}", positive=True) for k in
                      ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "volume_weight")])
        sw = m.get("scale_weights", {})
        weights.append([_num(path, sw.get(seg), f"{name}.scale_weights.{seg}") for seg in SCALE_SEGMENTS])
        if abs(sum(weights[-1]) - 1.0) > 1e-6:
            raise _fail(path, f"muscle {name} has scale_weights summing to {sum(weights[-1]):.6f}, not 1")
        for k in errors:
            errors[k].append(_num(path, m.get("errors", {}).get(k), f"{name}.errors.{k}"))
        pieces = m.get("pieces")
        if not isinstance(pieces, list) or not pieces:
            raise _fail(path, f"muscle {name} has no polynomial pieces")
        for p in pieces:
            exps = np.asarray(p.get("exponents"))
            coef = np.asarray(p.get("coefficients"), dtype=float)
            if (exps.ndim != 2 or exps.shape[1] != len(dofs) or coef.shape != (exps.shape[0],)
                    or not np.issubdtype(exps.dtype, np.integer) or exps.min() < 0
                    or exps.sum(axis=1).max() > MAX_DEGREE or not np.isfinite(coef).all()):
                raise _fail(path, f"muscle {name} has a malformed piece (exponents must be non-negative integers "
                            f"of total degree <= {MAX_DEGREE} over {len(dofs)} variables, one finite coefficient each)")
            dom = p.get("domain")
            if dom is None:
                if len(pieces) != 1:
                    raise _fail(path, f"muscle {name} has several pieces but one without a domain")
                piece = (-1.0, -np.inf, np.inf)
            else:
                var = dom.get("variable")
                if var not in dofs:
                    raise _fail(path, f"muscle {name} has a piece on variable {var!r} that it does not span")
                lo = -np.inf if dom.get("lower") is None else _num(path, dom["lower"], f"{name} piece lower")
                hi = np.inf if dom.get("upper") is None else _num(path, dom["upper"], f"{name} piece upper")
                piece = (float(VARIABLES.index(var)), lo, hi)
            full = np.zeros((exps.shape[0], len(VARIABLES)), dtype=np.int64)
            full[:, cols] = exps
            terms = {}
            for e, c in zip(map(tuple, full), coef):
                terms[e] = terms.get(e, 0.0) + float(c)
            pieces_out.append((i, piece, terms))
        names.append(name)
        spanned.append(dofs)
    if len(set(names)) != len(names):
        raise _fail(path, "lists a muscle twice")
    props = np.array(props)
    mono = sorted({e for _, _, terms in pieces_out for e in terms}, key=lambda e: (sum(e), e[::-1]))
    row = {e: r for r, e in enumerate(mono)}
    coefficients = np.zeros((len(mono), len(pieces_out)))
    for col, (_, _, terms) in enumerate(pieces_out):
        for e, c in terms.items():
            coefficients[row[e], col] = c
    meta = {k: v for k, v in doc.items() if k != "muscles"}
    return MusclePolynomials(
        names=tuple(names), spanned=tuple(spanned),
        max_isometric_force=props[:, 0], optimal_fiber_length=props[:, 1], tendon_slack_length=props[:, 2],
        volume_weight=props[:, 3], exponents=np.array(mono, dtype=np.int64).reshape(-1, len(VARIABLES)),
        coefficients=coefficients, piece_muscle=np.array([i for i, _, _ in pieces_out], dtype=np.int64),
        piece_domain=np.array([d for _, d, _ in pieces_out], dtype=float),
        length_scale=np.ones(len(names)), scale_weights=np.array(weights), reference_segment_lengths=ref_len,
        fit_errors={k: np.array(v) for k, v in errors.items()}, metadata=meta)


def read_polynomials(path: str | Path) -> MusclePolynomials:
    """Read and validate a muscle polynomial file (the generic, unscaled model).

    Raises
    ------
    InputError
        The file is missing, is not JSON, or any field is missing, malformed or non-finite.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise _fail(path, f"cannot be read ({exc.strerror})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _fail(path, f"is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return _parse(path, doc)


def load_muscle_model(*, scale: dict[str, float] | None = None, path: str | Path | None = None) -> MusclePolynomials:
    """The gait2392 muscle polynomials, optionally scaled to a subject.

    Scaling rule: each muscle's length and moment arms are multiplied by
    ``k_i = sum_b w_ib s_b`` over the body groups b = pelvis, thigh, shank, foot, where ``s_b`` is the
    subject/generic segment-length ratio and ``w_ib = (dL_i/ds_b) / L_i`` is the muscle's length
    sensitivity to scaling body group b, measured in OpenSim by ``tools/fit_muscles.py`` (rows sum to 1,
    so uniform scaling s gives k = s exactly, as OpenSim's own scaling of the whole model does). This is the first-order
    expansion of OpenSim's per-body scaling; the remaining error on OpenSim's scaled subject01 is in the
    file's ``validation`` block and docs/muscles.md.

    Parameters
    ----------
    scale : dict[str, float] or None
        Segment-length ratios subject / generic, keys among "pelvis", "thigh", "shank", "foot"
        (missing keys are 1). The generic lengths are ``reference_segment_lengths``.
    path : str or Path or None
        Polynomial file; default the packaged ``gait2392_polynomials.json``.

    Raises
    ------
    InputError
        Bad file, an unknown segment key or a ratio that is not a positive finite number.
    """
    model = read_polynomials(DEFAULT_PATH if path is None else path)
    if not scale:
        return model
    unknown = sorted(set(scale) - set(SCALE_SEGMENTS))
    if unknown:
        raise InputError("scale", f"has unknown segment(s) {unknown}", f"use only {list(SCALE_SEGMENTS)}")
    s = np.ones(len(SCALE_SEGMENTS))
    for j, seg in enumerate(SCALE_SEGMENTS):
        if seg in scale:
            v = scale[seg]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise InputError("scale", f"ratio for {seg} is {v!r}", "give a positive finite subject/generic ratio")
            s[j] = float(v)
    return replace(model, length_scale=model.scale_weights @ s)


def joint_variables(q: np.ndarray, side: str) -> np.ndarray:
    """The six polynomial variables u (T, 6), rad, of one leg from model q (T, 21): u = sign * q + offset."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != N_DOF:
        raise InputError("q", f"has shape {q.shape}, expected (T, {N_DOF})", "pass the kinematics' q array")
    if side not in MUSCLE_DOFS:
        raise InputError("side", f"is {side!r}", "use 'R' or 'L'")
    return q[:, list(MUSCLE_DOFS[side])] * Q_SIGN + Q_OFFSET


def _piece_mask(model: MusclePolynomials, u: np.ndarray) -> np.ndarray:
    """(T, n_pieces) float: 1 where a piece is used for its muscle at that frame, else 0."""
    var = model.piece_domain[:, 0].astype(int)
    uv = u[:, np.maximum(var, 0)]
    return ((var < 0) | ((uv >= model.piece_domain[:, 1]) & (uv < model.piece_domain[:, 2]))).astype(float)


def _selection(model: MusclePolynomials) -> np.ndarray:
    """(n_pieces, 43) matrix summing the pieces of each muscle, times the muscle's length scale."""
    sel = np.zeros((len(model.piece_muscle), model.n_muscles))
    sel[np.arange(len(model.piece_muscle)), model.piece_muscle] = model.length_scale[model.piece_muscle]
    return sel


def lengths(model: MusclePolynomials, q: np.ndarray) -> dict[str, np.ndarray]:
    """Muscle-tendon lengths of both legs, all frames at once (equation 8).

    Parameters
    ----------
    model : MusclePolynomials
    q : (T, 21) float64, rad (model convention, DESIGN DOF order)

    Returns
    -------
    {"R": (T, 43), "L": (T, 43)} float64, m; NaN in frames where the leg's muscle DOFs are NaN.
    """
    sel = _selection(model)
    out = {}
    for side in ("R", "L"):
        u = joint_variables(q, side)
        res = np.empty((len(u), model.n_muscles))
        for a in range(0, len(u), _CHUNK):
            ua = u[a:a + _CHUNK]
            res[a:a + _CHUNK] = ((monomials(ua, model.exponents) @ model.coefficients) * _piece_mask(model, ua)) @ sel
        res[np.isnan(u).any(axis=1)] = np.nan
        out[side] = res
    return out


def moment_arms(model: MusclePolynomials, q: np.ndarray) -> dict[str, np.ndarray]:
    """Moment-arm matrices D(q) of both legs on their 6 muscle DOFs, all frames at once (equation 9).

    ``D[t, k, i] = -dL_i/dq_k`` for k over ``MUSCLE_DOFS[side]`` (model q convention, signs included), so that
    the muscles' generalised forces are ``tau = D @ F`` with F >= 0 the tensions. By the chain rule
    ``dL/dq_k = sign_k dL/du_k`` (u = sign * q + offset).

    Parameters
    ----------
    model : MusclePolynomials
    q : (T, 21) float64, rad

    Returns
    -------
    {"R": (T, 6, 43), "L": (T, 6, 43)} float64, m (N·m per N); NaN where the leg's muscle DOFs are NaN.
    """
    sel = _selection(model)
    out = {}
    for side in ("R", "L"):
        u = joint_variables(q, side)
        res = np.empty((len(u), len(VARIABLES), model.n_muscles))
        for a in range(0, len(u), _CHUNK):
            ua = u[a:a + _CHUNK]
            mask = _piece_mask(model, ua)
            for k, mono in enumerate(_derivatives(_powers(ua), model.exponents)):
                res[a:a + _CHUNK, k] = -Q_SIGN[k] * (((mono @ model.coefficients) * mask) @ sel)
        res[np.isnan(u).any(axis=1)] = np.nan
        out[side] = res
    return out


def model_scale(model: Model) -> dict[str, float]:
    """Subject segment lengths over gait2392's, for scaling the muscle paths (docs/muscles.md):
    pelvis = hip centre to hip centre, thigh = hip to knee centre, shank = knee to ankle centre,
    foot = ankle centre to the MTP joint (the MT2 marker), means of both sides."""
    ref = load_muscle_model().reference_segment_lengths
    g = model.geometry
    foot = []
    for s in "RL":
        name = f"{s}MT2"
        if name in model.marker_names:
            ankle_in_foot = np.array([g.stj_offset[s], 0.0, 0.0])
            foot.append(float(np.linalg.norm(model.marker_local[model.marker_index(name)] - ankle_in_foot)))
    own = {"pelvis": float(np.linalg.norm(g.hip["R"] - g.hip["L"])),
           "thigh": float(np.mean([g.thigh_length[s] for s in "RL"])),
           "shank": float(np.mean([g.shank_length[s] for s in "RL"]))}
    if foot:
        own["foot"] = float(np.mean(foot))
    return {k: own[k] / ref[k] for k in own if k in ref and ref[k] > 0}
