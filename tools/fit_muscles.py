"""Fit gait2392's 43 right-leg muscle-tendon lengths as polynomials of the HBM-Gait joint angles.

Writes ``gaittool/muscles/data/gait2392_polynomials.json`` (HBM-Gait manual §5.3, equations 8-9;
van den Bogert et al. 2013). Needs the optional ``opensim`` package (``pip install opensim==4.6``,
the ``tools`` extra); gaittool itself never imports OpenSim.

Usage (from the repository root; 25-60 s on 2 cores, deterministic for a given seed)::

    python tools/fit_muscles.py [--model PATH] [--subject PATH] [--out PATH] [--seed 0]

Method
------
1. Map the six polynomial variables u (rad, clinical-like; ``gaittool.muscles.polynomial.VARIABLES``)
   onto gait2392's coordinates of the right leg::

       hip_flexion_r    =  u_HipFlexion          (= -q[RHipFlex])
       hip_adduction_r  =  u_HipAdduction        (=  q[RHipAbAd])
       hip_rotation_r   =  u_HipInternalRotation (=  q[RHipRot])
       knee_angle_r     = -u_KneeFlexion         (= -q[RKneeFlex]; gait2392: negative = flexion)
       ankle_angle_r    =  u_AnkleDorsiflexion   (= pi/2 - q[RAnkleFlex])
       subtalar_angle_r = -u_Pronation           (= +q[RAnklePron], q is supination; gait2392: positive = inversion)
       mtp_angle_r = 0, every other coordinate 0 (the default pose).

   The signs are checked on the model below (``_check_signs``) from the moment arms of muscles
   whose action is unambiguous.
2. Find the variables each muscle spans (length change > 0.01 mm over the fit range).
3. Sample uniformly over the fit range (training and held-out sets); lengths from OpenSim, moment arms
   dL/du by central differences (h = 1e-5 rad) of OpenSim's lengths.
4. Least-squares fit of the full polynomial of total degree <= 4 in the spanned variables to the lengths
   and their derivatives together. Iliacus and psoas lose a via point (ConditionalPathPoint P3, the pelvic
   brim) above 45 deg hip flexion: they get two pieces, split at u_HipFlexion = 45 deg.
5. Body-scaling sensitivities: scale each body group (pelvis; femur; tibia; talus+calcn+toes) by 1.02 in
   OpenSim and record w_b = (dL/ds_b)/L per muscle (median over 300 gait poses), rows normalised to sum 1
   (raw sums 0.996-1.013; scaling the whole model by s scales every length by s exactly); see
   ``gaittool.muscles.polynomial.load_muscle_model``.
6. Validation against OpenSim's scaled subject01 model: lengths at held-out gait poses, generic
   polynomial vs scaled polynomial.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gaittool.io.atomic import atomic_write_text  # noqa: E402
from gaittool.muscles.polynomial import (  # noqa: E402
    MAX_DEGREE, SCALE_SEGMENTS, VARIABLES, monomial_exponents, monomials,
)

SHARED = REPO / ".." / "shared" / "data" / "opensim" / "opensim-models"
GENERIC = SHARED / "Models" / "Gait2392_Simbody" / "gait2392_thelen2003muscle.osim"
SUBJECT = SHARED / "Pipelines" / "Gait2392_Simbody" / "OutputReference" / "subject01_simbody.osim"
OUT = REPO / "gaittool" / "muscles" / "data" / "gait2392_polynomials.json"

#: gait2392 coordinate and sign for each polynomial variable: coordinate = sign * u.
COORDS = (("hip_flexion_r", 1.0), ("hip_adduction_r", 1.0), ("hip_rotation_r", 1.0),
          ("knee_angle_r", -1.0), ("ankle_angle_r", 1.0), ("subtalar_angle_r", -1.0))
#: Fit range (deg) of each variable: gait and more.
FIT_RANGE = ((-30.0, 90.0), (-30.0, 20.0), (-30.0, 30.0), (-5.0, 110.0), (-40.0, 30.0), (-25.0, 25.0))
#: Gait range (deg), a subset used for the second set of held-out errors.
GAIT_RANGE = ((-20.0, 45.0), (-12.0, 12.0), (-15.0, 15.0), (0.0, 75.0), (-30.0, 20.0), (-12.0, 12.0))
#: Muscles fitted in two pieces: (variable, breakpoint deg) from gait2392's ConditionalPathPoint ranges.
PIECEWISE = {"iliacus": ("HipFlexion", 45.0), "psoas": ("HipFlexion", 45.0)}
BODY_GROUPS = {"pelvis": ("pelvis",), "thigh": ("femur_r",), "shank": ("tibia_r",),
               "foot": ("talus_r", "calcn_r", "toes_r")}
H = 1e-5
SCALE_STEP = 0.02


class Sampler:
    """OpenSim model wrapper: right-leg muscle lengths at poses given in the polynomial variables."""

    def __init__(self, osim, model):
        self.osim = osim
        self.model = model
        self.state = model.initSystem()
        cs = model.getCoordinateSet()
        self.coords = [cs.get(name) for name, _ in COORDS]
        self.signs = np.array([s for _, s in COORDS])
        allm = model.getMuscles()
        self.muscles = [allm.get(i) for i in range(allm.getSize()) if allm.get(i).getName().endswith("_r")
                        and not allm.get(i).getName().startswith(("ercspn", "intobl", "extobl"))]
        self.names = [m.getName()[:-2] for m in self.muscles]
        assert len(self.muscles) == 43, len(self.muscles)

    def lengths(self, u: np.ndarray) -> np.ndarray:
        """(N, 43) muscle-tendon lengths, m, at poses u (N, 6) rad."""
        out = np.empty((len(u), len(self.muscles)))
        vals = u * self.signs
        for n, row in enumerate(vals):
            for c, v in zip(self.coords, row):
                c.setValue(self.state, float(v), False)
            self.model.realizePosition(self.state)
            out[n] = [m.getLength(self.state) for m in self.muscles]
        return out

    def derivatives(self, u: np.ndarray) -> np.ndarray:
        """(N, 6, 43) dL/du by central differences, m/rad."""
        out = np.empty((len(u), 6, len(self.muscles)))
        for k in range(6):
            e = np.zeros(6)
            e[k] = H
            out[:, k] = (self.lengths(u + e) - self.lengths(u - e)) / (2 * H)
        return out

    def moment_arm(self, u: np.ndarray, muscle: str, k: int) -> float:
        """OpenSim's own moment arm (-dL/dcoordinate) of a muscle about coordinate k at pose u, m."""
        for c, v in zip(self.coords, u * self.signs):
            c.setValue(self.state, float(v), False)
        self.model.realizePosition(self.state)
        m = self.muscles[self.names.index(muscle)]
        return m.computeMomentArm(self.state, self.coords[k])

    def segment_lengths(self) -> dict[str, float]:
        """gait2392 reference segment lengths, m, in the default pose (all coordinates 0)."""
        for c in self.model.getCoordinateSet():
            c.setValue(self.state, 0.0, False)
        self.model.realizePosition(self.state)
        bs = self.model.getBodySet()

        def origin(name):
            p = bs.get(name).getPositionInGround(self.state)
            return np.array([p.get(0), p.get(1), p.get(2)])

        return {"pelvis": float(np.linalg.norm(origin("femur_r") - origin("femur_l"))),
                "thigh": float(np.linalg.norm(origin("femur_r") - origin("tibia_r"))),
                "shank": float(np.linalg.norm(origin("tibia_r") - origin("talus_r"))),
                "foot": float(np.linalg.norm(origin("talus_r") - origin("toes_r")))}


def _uniform(rng, n: int, ranges) -> np.ndarray:
    lo, hi = np.radians(np.array(ranges)).T
    return lo + (hi - lo) * rng.random((n, len(ranges)))


def _check_signs(sp: Sampler) -> None:
    """Assert the variable map on muscles whose action is textbook (OpenSim moment arm = -dL/dcoordinate)."""
    u0 = np.radians([10.0, 0.0, 0.0, 20.0, 0.0, 0.0])
    expect = [("rect_fem", 0, +1), ("glut_max2", 0, -1), ("add_long", 1, +1), ("glut_med2", 1, -1),
              ("glut_min1", 2, +1), ("quad_fem", 2, -1), ("vas_lat", 3, +1), ("tib_ant", 4, +1),
              ("soleus", 4, -1), ("tib_post", 5, +1), ("per_long", 5, -1)]
    for muscle, k, sign in expect:
        ma = sp.moment_arm(u0, muscle, k)          # about the gait2392 coordinate
        assert np.sign(ma) == sign, (muscle, COORDS[k][0], ma)


def _spanned(sp: Sampler, rng) -> list[tuple[int, ...]]:
    u = _uniform(rng, 60, FIT_RANGE)
    base = sp.lengths(u)
    span = np.zeros((6, 43), dtype=bool)
    lo, hi = np.radians(np.array(FIT_RANGE)).T
    for k in range(6):
        for val in (lo[k], hi[k]):
            v = u.copy()
            v[:, k] = val
            span[k] |= np.abs(sp.lengths(v) - base).max(axis=0) > 1e-5
    return [tuple(np.flatnonzero(span[:, i])) for i in range(43)]


def _fit_piece(u, L, dL, cols):
    """Least squares on lengths and derivatives: returns exponents (n, k) and coefficients (n,)."""
    E = monomial_exponents(len(cols), MAX_DEGREE)
    us = u[:, cols]
    rows = [monomials(us, E)] + [monomials(us, E, derivative=j) for j in range(len(cols))]
    rhs = [L] + [dL[:, c] for c in cols]
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    scale = np.abs(A).max(axis=0)
    coef = np.linalg.lstsq(A / scale, b, rcond=None)[0] / scale
    return E, coef


def _evaluate(pieces, u, cols):
    """Length (N,) and derivatives (N, len(cols)) of a fitted muscle."""
    L = np.zeros(len(u))
    d = np.zeros((len(u), len(cols)))
    us = u[:, cols]
    for mask_fn, E, c in pieces:
        m = mask_fn(u)
        L += np.where(m, monomials(us, E) @ c, 0.0)
        for j in range(len(cols)):
            d[:, j] += np.where(m, monomials(us, E, derivative=j) @ c, 0.0)
    return L, d


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _scaled_model(osim, path: Path, group: str, factor: float):
    model = osim.Model(str(path))
    state = model.initSystem()
    ss = osim.ScaleSet()
    for body in BODY_GROUPS[group]:
        sc = osim.Scale()
        sc.setSegmentName(body)
        sc.setScaleFactors(osim.Vec3(factor))
        sc.setApply(True)
        ss.cloneAndAppend(sc)
    model.scale(state, ss, True, -1.0)
    return model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=GENERIC)
    ap.add_argument("--subject", type=Path, default=SUBJECT)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-train", type=int, default=8000)
    ap.add_argument("--n-test", type=int, default=2000)
    args = ap.parse_args(argv)
    import opensim as osim  # the optional 'tools' extra

    osim.Logger.removeFileSink()          # no opensim.log in the working directory
    t0 = time.time()
    rng = np.random.default_rng(args.seed)
    sp = Sampler(osim, osim.Model(str(args.model)))
    _check_signs(sp)
    ref_len = sp.segment_lengths()
    spans = _spanned(sp, rng)
    u_tr = _uniform(rng, args.n_train, FIT_RANGE)
    u_te = _uniform(rng, args.n_test, FIT_RANGE)
    u_ga = _uniform(rng, args.n_test, GAIT_RANGE)
    data = {}
    for key, u in (("train", u_tr), ("test", u_te), ("gait", u_ga)):
        data[key] = (sp.lengths(u), sp.derivatives(u))
        print(f"sampled {key}: {len(u)} poses, {time.time() - t0:.0f} s", flush=True)

    ms = sp.muscles
    fmax = np.array([m.getMaxIsometricForce() for m in ms])
    lopt = np.array([m.getOptimalFiberLength() for m in ms])
    lts = np.array([m.getTendonSlackLength() for m in ms])
    vol = fmax * lopt
    vol = vol / vol.mean()

    # body-scaling sensitivities w_b = (L_b / L - 1) / (s - 1), median over gait poses
    u_sc = u_ga[:300]
    L0 = sp.lengths(u_sc)
    weights = np.zeros((43, len(SCALE_SEGMENTS)))
    for j, group in enumerate(SCALE_SEGMENTS):
        sg = Sampler(osim, _scaled_model(osim, args.model, group, 1.0 + SCALE_STEP))
        weights[:, j] = np.median((sg.lengths(u_sc) / L0 - 1.0) / SCALE_STEP, axis=0)
    print(f"scaling sensitivities: {time.time() - t0:.0f} s; row sums {weights.sum(1).min():.4f}.."
          f"{weights.sum(1).max():.4f} (normalised to 1)", flush=True)
    weights /= weights.sum(axis=1, keepdims=True)   # uniform scaling s must give s * L exactly

    muscles, fitted = [], []
    for i, name in enumerate(sp.names):
        cols = list(spans[i])
        L_tr, d_tr = data["train"][0][:, i], data["train"][1][:, :, i]
        if name in PIECEWISE:
            var, brk = PIECEWISE[name]
            v, b = VARIABLES.index(var), math.radians(brk)
            assert v in cols
            domains = [(None, b), (b, None)]
        else:
            v, domains = None, [(None, None)]
        pieces, json_pieces = [], []
        for lo, hi in domains:
            def mask_fn(u, lo=lo, hi=hi, v=v):
                if v is None:
                    return np.ones(len(u), dtype=bool)
                return (u[:, v] >= (-np.inf if lo is None else lo)) & (u[:, v] < (np.inf if hi is None else hi))
            # keep central differences that straddle the breakpoint out of the fit
            m = mask_fn(u_tr)
            if v is not None:
                m &= np.abs(u_tr[:, v] - math.radians(PIECEWISE[name][1])) > 10 * H
            E, c = _fit_piece(u_tr[m], L_tr[m], d_tr[m], cols)
            pieces.append((mask_fn, E, c))
            piece = {"exponents": E.tolist(), "coefficients": [float(x) for x in c]}
            piece["domain"] = None if v is None else {"variable": VARIABLES[v], "lower": lo, "upper": hi}
            json_pieces.append(piece)
        errs = {}
        for key, suffix in (("test", ""), ("gait", "_gait")):
            u = u_te if key == "test" else u_ga
            Lp, dp = _evaluate(pieces, u, cols)
            errs["length_rms" + suffix] = _rms(Lp - data[key][0][:, i])
            errs["moment_arm_rms" + suffix] = _rms(dp - data[key][1][:, cols, i])
            errs["length_max" + suffix] = float(np.abs(Lp - data[key][0][:, i]).max())
        fitted.append((pieces, cols))
        muscles.append({
            "name": name, "side": "R", "opensim_name": name + "_r",
            "dofs": [VARIABLES[c] for c in cols],
            "max_isometric_force": float(fmax[i]), "optimal_fiber_length": float(lopt[i]),
            "tendon_slack_length": float(lts[i]), "volume_weight": float(vol[i]),
            "scale_weights": {seg: float(weights[i, j]) for j, seg in enumerate(SCALE_SEGMENTS)},
            "errors": errs, "pieces": json_pieces,
        })
        print(f"{name:10s} dofs={[VARIABLES[c][:8] for c in cols]} L_rms={errs['length_rms'] * 1e3:.3f} mm "
              f"d_rms={errs['moment_arm_rms'] * 1e3:.3f} mm  gait: {errs['length_rms_gait'] * 1e3:.3f} / "
              f"{errs['moment_arm_rms_gait'] * 1e3:.3f} mm", flush=True)

    # validation on OpenSim's scaled subject01
    validation = {}
    if args.subject.exists():
        ss = Sampler(osim, osim.Model(str(args.subject)))
        subj_len = ss.segment_lengths()
        ratios = {seg: subj_len[seg] / ref_len[seg] for seg in SCALE_SEGMENTS}
        u_v = u_ga[:500]
        L_subj = ss.lengths(u_v)
        L_gen = np.column_stack([_evaluate(p, u_v, c)[0] for p, c in fitted])
        k = weights @ np.array([ratios[s] for s in SCALE_SEGMENTS]) + (1 - weights.sum(1))
        k_mean = np.array([np.mean([ratios[s] for s in SCALE_SEGMENTS if weights[i, SCALE_SEGMENTS.index(s)] > 0.05])
                           for i in range(43)])
        err_gen = np.abs(L_gen - L_subj)
        err_sc = np.abs(L_gen * k - L_subj)
        err_mean = np.abs(L_gen * k_mean - L_subj)
        validation = {
            "subject_model": "subject01_simbody.osim (OpenSim Gait2392 pipeline OutputReference)",
            "subject_segment_lengths": subj_len, "subject_ratios": ratios,
            "poses": "500 uniform random poses over the gait range",
            "length_error_generic_median_m": float(np.median(err_gen)),
            "length_error_generic_max_m": float(err_gen.max()),
            "length_error_scaled_median_m": float(np.median(err_sc)),
            "length_error_scaled_p95_m": float(np.percentile(err_sc, 95)),
            "length_error_scaled_max_m": float(err_sc.max()),
            "length_error_scaled_rms_per_muscle_m": {n: _rms(err_sc[:, i]) for i, n in enumerate(sp.names)},
            "length_error_mean_ratio_rule_median_m": float(np.median(err_mean)),
        }
        print(f"subject01: ratios {ratios}; median |dL| generic {np.median(err_gen) * 1e3:.2f} mm, "
              f"scaled {np.median(err_sc) * 1e3:.2f} mm (p95 {np.percentile(err_sc, 95) * 1e3:.2f}, "
              f"max {err_sc.max() * 1e3:.2f}), mean-ratio rule {np.median(err_mean) * 1e3:.2f} mm", flush=True)

    doc = {
        "format": "gaittool-muscle-polynomials",
        "version": 1,
        "model": "gait2392 (OpenSim Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim, opensim-models "
                 "commit 20a888b9655e73fb84963d6e03eee3752cf6074b), right leg; the left leg uses the same "
                 "polynomials in its mirrored q",
        "attribution": {
            "model": "gait2392 by Delp, Loan, Hoy, Zajac, Topp, Rosen, Thelen, Anderson, Seth",
            "reference": "Delp SL, Anderson FC, Arnold AS, Loan P, Habib A, John CT, Guendelman E, Thelen DG. "
                         "OpenSim: open-source software to create and analyze dynamic simulations of movement. "
                         "IEEE Trans Biomed Eng 54(11):1940-1950, 2007; Delp et al. 1990 (muscle parameters)",
            "license": "Creative Commons Attribution 3.0 (CC BY 3.0), http://creativecommons.org/licenses/by/3.0/",
            "software": f"OpenSim {osim.__version__} (opensim.stanford.edu); fitted by gaittool tools/fit_muscles.py",
        },
        "variables": {
            "names": list(VARIABLES),
            "unit": "rad",
            "from_q": "u = sign * q[MUSCLE_DOFS[side]] + offset",
            "q_dofs": ["HipFlex", "HipAbAd", "HipRot", "KneeFlex", "AnkleFlex", "AnklePron"],
            "sign": [-1, 1, 1, 1, -1, -1],
            "offset": [0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0],
            "gait2392_coordinate": [c for c, _ in COORDS],
            "gait2392_sign": [s for _, s in COORDS],
            "notes": "gait2392 coordinate = gait2392_sign * u; mtp_angle and all other coordinates 0. "
                     "Pronation = -subtalar_angle is an approximation: gait2392's subtalar axis "
                     "(Inman) and HBM-Gait's STJ axis (Isman & Inman 1969) differ.",
        },
        "length_model": "L = sum_t c_t prod_j u_j^e_tj (manual eq. 8), total degree <= 4; a piece is used where "
                        "lower <= u[variable] < upper (null = unbounded)",
        "fit_range_deg": dict(zip(VARIABLES, FIT_RANGE)),
        "gait_range_deg": dict(zip(VARIABLES, GAIT_RANGE)),
        "samples": {"train": args.n_train, "test": args.n_test, "seed": args.seed,
                    "moment_arms": f"central differences of OpenSim lengths, h = {H} rad"},
        "errors_definition": "held-out RMS over poses (and spanned variables for moment arms), m and m/rad; "
                             "'_gait' over the gait range",
        "reference_segment_lengths": ref_len,
        "segment_definitions": {
            "pelvis": "distance between the hip joint centres",
            "thigh": "hip joint centre to knee joint centre (tibia origin) at knee angle 0",
            "shank": "knee joint centre to ankle joint centre (talus origin)",
            "foot": "ankle joint centre to the metatarsophalangeal joint centre (toes origin)",
        },
        "scale_weights_definition": "w_b = (dL/ds_b) / L: relative length change per relative scaling of body "
                                    "group b (pelvis; femur; tibia; talus+calcn+toes), OpenSim Model.scale by "
                                    "1.02, median over 300 gait poses, each row normalised to sum 1",
        "volume_weight_definition": "Fmax * optimal fibre length, normalised to mean 1 (manual §5.3)",
        "validation": validation,
        "muscles": muscles,
    }
    atomic_write_text(args.out, json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB) in {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
