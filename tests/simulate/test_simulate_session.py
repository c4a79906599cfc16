"""Synthetic sessions: files, ground truth and the physics they must satisfy."""
from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gaittool.io.c3d import read_c3d
from gaittool.model.fk import marker_positions
from gaittool.simulate.effects import MEDIAL, Effects
from gaittool.simulate.session import SessionSpec, quat_to_matrix, simulate_session, true_joint_centres
from gaittool.simulate.subject import make_subject

CLEAN = Effects.none()
SUBJECT = make_subject()
BW = SUBJECT.mass * 9.81


@pytest.fixture(scope="module")
def overground(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("og")
    simulate_session(out, SessionSpec(seed=5, effects=CLEAN, n_walks=1))
    return out


@pytest.fixture(scope="module")
def treadmill(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tm")
    simulate_session(out, SessionSpec(seed=5, effects=CLEAN, treadmill=True, functional=False, treadmill_duration=8.0))
    return out


@pytest.fixture(scope="module")
def noisy(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("noisy")
    # every effect except the placement offsets (which move the anatomical landmarks themselves)
    simulate_session(out, SessionSpec(seed=11, n_walks=1, functional=False, effects=Effects(placement=False)))
    return out


def _ezc3d_plates(path: Path):
    import ezc3d
    return ezc3d.c3d(str(path), extract_forceplat_data=True)["data"]["platform"]


def test_session_folder_has_the_trials_and_a_valid_session_toml(overground):
    from gaittool.session import parse_session_toml

    cfg = parse_session_toml(overground / "session.toml")
    assert cfg.trials.static == "static.c3d" and cfg.trials.walking == ("walk01.c3d",)
    assert cfg.trials.functional_hip_left == "hip_left.c3d"
    assert cfg.subject.mass == pytest.approx(72.0) and cfg.subject.sex == "male"
    for name in ("static", "hip_right", "hip_left", "knee_right", "knee_left", "walk01"):
        assert (overground / f"{name}.c3d").exists() and (overground / f"{name}.truth.npz").exists()


@pytest.mark.parametrize("trial", ["static", "hip_left", "knee_right", "walk01"])
def test_truth_q_reproduces_the_written_markers(overground, trial):
    t = read_c3d(overground / f"{trial}.c3d")
    with np.load(overground / f"{trial}.truth.npz") as z:
        X = marker_positions(SUBJECT.model, z["q"].astype(float))
    names = SUBJECT.model.marker_names
    for i, n in enumerate(names):
        np.testing.assert_allclose(t.markers[n], X[:, i], atol=5e-5)


def test_static_calibrates_to_the_true_joint_centres_within_1mm(overground):
    from gaittool.model.calibrate import calibrate_static, model_joint_centres_static

    t = read_c3d(overground / "static.c3d")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = calibrate_static(t, t.subject)
    est = model_joint_centres_static(model)
    for k, v in true_joint_centres(overground).items():
        assert np.linalg.norm(est[k] - v) < 1e-3, k


@pytest.mark.parametrize("hip_method", ["harrington", "functional"])
def test_session_calibration_with_functional_trials_reads_the_true_static_pose(overground, tmp_path, hip_method):
    """q_static is the static trial's own pose (docs/decisions.md, issue 17): 8 deg anterior pelvic
    tilt over vertical thighs reads hip flexion -8 deg in q (8 deg clinical), knees 0, ankles 90;
    the functional knee axes (and hip centres) of clean trials give it back exactly."""
    import shutil

    from gaittool.pipeline import calibrate_session

    folder = tmp_path / "session"
    shutil.copytree(overground, folder, ignore=shutil.ignore_patterns("gaittool"))
    with open(folder / "session.toml", "a", encoding="utf-8") as f:
        f.write(f'\n[options]\nhip_method = "{hip_method}"\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, _, _ = calibrate_session(folder)
    methods = model.calibration["methods"]
    assert methods["Rknee"].startswith("functional") and methods["Lknee"].startswith("functional")
    assert methods["hip"].startswith("functional") == (hip_method == "functional")
    with np.load(folder / "static.truth.npz") as z:
        q_true = np.median(z["q"].astype(float), axis=0)
    assert np.degrees(q_true[[9, 10, 15, 16]]) == pytest.approx([-8.0, -8.0, 0.0, 0.0], abs=1e-3)
    np.testing.assert_allclose(np.degrees(model.q_static[3:]), np.degrees(q_true[3:]), atol=0.01)   # deg
    np.testing.assert_allclose(model.q_static[:3], q_true[:3], atol=1e-4)                            # m
    est = model.calibration["joint_centres_static"]
    for k, v in true_joint_centres(folder).items():
        assert np.linalg.norm(np.asarray(est[k]) - v) < 1e-4, k


def test_static_with_noise_and_artefact_calibrates_within_5mm(noisy):
    from gaittool.model.calibrate import calibrate_static, model_joint_centres_static

    t = read_c3d(noisy / "static.c3d")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = calibrate_static(t, t.subject)
    est = model_joint_centres_static(model)
    for k, v in true_joint_centres(noisy / "static.truth.npz").items():
        assert np.linalg.norm(est[k] - v) < 5e-3, k


def test_functional_ranges_meet_the_manual(overground):
    with np.load(overground / "hip_right.truth.npz") as z:
        q = z["q"].astype(float)
    flex, abd = -np.degrees(q[:, 9]), -np.degrees(q[:, 11])   # clinical hip flexion, abduction
    assert np.ptp(flex) >= 60 and abd.max() >= 30
    with np.load(overground / "knee_left.truth.npz") as z:
        knee = np.degrees(z["q"][:, 16])
    assert knee.max() == pytest.approx(90, abs=1) and knee.min() < 5
    crossings = np.sum((knee[1:] > 45) & (knee[:-1] <= 45))
    assert crossings == 5


def test_plate_channels_convert_back_to_the_generated_forces(overground, treadmill):
    for path, truth in ((overground / "walk01.c3d", overground / "walk01.truth.npz"),
                        (treadmill / "treadmill.c3d", treadmill / "treadmill.truth.npz")):
        plates = _ezc3d_plates(path)          # ezc3d's own plate equations (type 2 and type 4)
        with np.load(truth) as z:
            pf, pc = z["plate_force"], z["plate_cop"]
        for i, p in enumerate(plates):
            F = p["force"].T[::10]
            np.testing.assert_allclose(F, pf[:, i], atol=2e-3 * BW)
            ok = np.isfinite(pc[:, i, 0]) & (pf[:, i, 2] > 50)
            cop = p["center_of_pressure"].T[::10] / 1000.0
            np.testing.assert_allclose(cop[ok, :2], pc[ok, i, :2], atol=1e-3)


def test_walkway_has_clean_plates_and_one_double_contact(overground):
    with np.load(overground / "walk01.truth.npz") as z:
        pf, grf, contact = z["plate_force"], z["grf_force"], z["contact"]
    both = contact.all(1) & (grf[:, :, 2] > 50).all(1)
    # FP3 carries both feet at once in some double support; FP1 and FP2 never do
    assert np.any(both & (np.abs(pf[:, 2, 2] - grf[:, :, 2].sum(1)) < 1.0))
    for i in (0, 1):
        loaded = pf[:, i, 2] > 20
        assert loaded.any()
        single = np.isclose(pf[loaded, i, 2], grf[loaded, 0, 2], atol=1.0) | np.isclose(pf[loaded, i, 2], grf[loaded, 1, 2], atol=1.0)
        assert single.all()


def test_vertical_impulse_over_every_stride_is_body_weight_times_stride_time(treadmill):
    t = read_c3d(treadmill / "treadmill.c3d")
    plates = _ezc3d_plates(treadmill / "treadmill.c3d")
    Fz = sum(p["force"][2] for p in plates)
    hs = [e.time for e in t.events if e.label == "Foot Strike" and e.side == "R"]
    assert len(hs) >= 5
    for a, b in zip(hs[:-1], hs[1:]):
        i, j = int(round(a * 1000)), int(round(b * 1000))
        impulse = Fz[i:j].sum() / 1000.0
        assert impulse == pytest.approx(BW * (b - a), rel=0.01)


def test_belt_speed_and_events_match_the_truth(treadmill):
    t = read_c3d(treadmill / "treadmill.c3d")
    with np.load(treadmill / "treadmill.truth.npz") as z:
        times, sides, labels = z["event_time"], z["event_side"], z["event_label"]
        speed, stride = float(z["st_walking_speed"]), float(z["st_stride_time"])
    np.testing.assert_allclose(t.belt_speeds["left"], 1.3)
    assert [(e.side, e.label) for e in t.events] == list(zip(sides, labels))
    np.testing.assert_allclose([e.time for e in t.events], times, atol=1e-6)
    assert speed == pytest.approx(1.3, rel=0.005)          # strides vary: the few of 8 s average 1.3 m/s
    assert stride == pytest.approx(120.0 / 111.1, rel=0.03)    # ~7 strides of three lengths (+-3.5 %)


def _foot_frame(z, seg, n):
    return quat_to_matrix(z["segment_quat"][n, seg].astype(float)), z["segment_o"][n, seg].astype(float)


def test_stance_foot_stays_nearly_planted(overground):
    """The forefoot pivot moves < 15 mm and the heel pivot < 15 mm while they carry the foot."""
    with np.load(overground / "walk01.truth.npz") as z:
        R = quat_to_matrix(z["segment_quat"].astype(float))
        o = z["segment_o"].astype(float)
        contact = z["contact"]
    for i, (side, seg) in enumerate((("R", 7), ("L", 8))):
        sole = SUBJECT.sole[side]
        heel = o[:, seg] + np.einsum("tij,j->ti", R[:, seg], sole["heel"])
        st = contact[:, i]
        edges = np.flatnonzero(np.diff(st.astype(int)) != 0) + 1
        for a, b in zip(np.r_[0, edges], np.r_[edges, len(st)]):
            if st[a] and a > 0 and b < len(st):
                n = b - a
                mid = slice(a + int(0.1 * n), a + int(0.3 * n))
                assert np.ptp(heel[mid, :2], axis=0).max() < 0.015


def _outside_by(poly: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (m) of points (n, 2) outside a convex polygon (k, 2); 0 inside."""
    from matplotlib.path import Path as MPath

    a, b = poly, np.roll(poly, -1, 0)
    ab = b - a
    t = np.clip(np.einsum("nkj,kj->nk", points[:, None] - a, ab) / (ab**2).sum(1), 0, 1)
    d = np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=2).min(1)
    return np.where(MPath(poly).contains_points(points, radius=1e-9), 0.0, d)


def test_cop_inside_the_foot_outline_whenever_the_force_exceeds_20N(overground):
    """The outline is the footprint: the sole of the level foot in mid-stance, on the floor (the
    toes stay on the floor while the heel rises, so the floor outline does not shrink). Within
    20 mm of it in the first 30 ms and the last 20 ms of a stance (the landing heel is still
    coming down over the first 10 % of stance while the steep load transfer loads it), within
    12 mm otherwise (the lateral and push-off excursions of the designed path)."""
    with np.load(overground / "walk01.truth.npz") as z:
        cop, F, contact = z["grf_cop"], z["grf_force"], z["contact"]
        n_checked = 0
        for i, (side, seg) in enumerate((("R", 7), ("L", 8))):
            st = contact[:, i].astype(int)
            edges = np.flatnonzero(np.diff(st) != 0) + 1
            for a, b in zip(np.r_[0, edges], np.r_[edges, len(st)]):
                if not st[a] or a == 0 or b == len(st):
                    continue          # only whole stances inside the trial
                Rn, on = _foot_frame(z, seg, a + int(0.35 * (b - a)))
                poly = (on + SUBJECT.sole[side]["outline"] @ Rn.T)[:, :2]
                loaded = np.flatnonzero(F[a:b, i, 2] > 20) + a
                out = _outside_by(poly, cop[loaded, i, :2].astype(float))
                edge = (loaded - a < 4) | (b - loaded <= 3)
                assert out.max() <= 0.020 and out[~edge].max() <= 0.012, (side, a, out.max(), out[~edge].max())
                n_checked += len(loaded)
    assert n_checked > 100


def test_measurement_effects_are_applied(noisy):
    s = read_c3d(noisy / "static.c3d")
    w = read_c3d(noisy / "walk01.c3d")
    assert all(m in s.markers for m in MEDIAL)
    assert not any(m in w.markers for m in MEDIAL)
    assert sum(np.isnan(v[:, 0]).sum() for v in w.markers.values()) > 0
    with np.load(noisy / "walk01.truth.npz") as z:
        X = marker_positions(SUBJECT.model, z["q"].astype(float))
    d = np.linalg.norm(w.markers["RHEE"] - X[:, SUBJECT.model.marker_names.index("RHEE")], axis=1)
    assert 0.5e-3 < np.nanmedian(d) < 15e-3


def test_same_seed_gives_the_same_bytes(tmp_path):
    spec = SessionSpec(seed=9, n_walks=1, functional=False, walk_duration=3.5)
    simulate_session(tmp_path / "a", spec)
    simulate_session(tmp_path / "b", spec)
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    simulate_session(tmp_path / "c", replace(spec, seed=10))
    assert (tmp_path / "c" / "walk01.c3d").read_bytes() != (tmp_path / "a" / "walk01.c3d").read_bytes()


def test_cli_writes_a_session_and_rejects_a_bad_preset(tmp_path):
    from gaittool.cli import main

    assert main(["simulate", str(tmp_path / "s"), "--no-functional", "--walks", "1", "--clean"]) == 0
    assert (tmp_path / "s" / "walk01.c3d").exists()
    assert main(["simulate", str(tmp_path / "t"), "--preset", "running"]) == 2


def test_stride_clock_varies_the_stride_time_by_its_cv_and_keeps_the_total():
    """Stride-to-stride variability (healthy adults: CV 1.5-3 %, Hausdorff et al. 1996): 400 strides of
    the clock have a stride-time CV of 2.5 % ± 0.25 % and last exactly 400 T; t(0) = 0."""
    from gaittool.simulate.session import stride_clock

    clock = stride_clock(400, 1.08, np.random.default_rng(3), cv=0.025)
    starts = clock(np.arange(401.0))
    d = np.diff(starts)
    assert starts[0] == pytest.approx(0.0, abs=1e-12)
    assert starts[-1] == pytest.approx(400 * 1.08, rel=1e-12)
    assert d.std(ddof=1) / d.mean() == pytest.approx(0.025, abs=0.0025)


def test_treadmill_strides_vary_and_their_loads_stay_those_of_the_motion(treadmill):
    """The true stride times differ (CV 0.5-4.5 % over the few strides of 8 s) while the pelvis
    residual of the true ground reactions stays ~0 (the loads follow the warped motion)."""
    with np.load(treadmill / "treadmill.truth.npz") as z:
        hs = np.array([t for t, s, l in zip(z["event_time"], z["event_side"], z["event_label"])
                       if s == "R" and l == "Foot Strike"])
        tau = z["tau"]
    d = np.diff(hs)
    assert 0.005 < d.std(ddof=1) / d.mean() < 0.045
    assert np.abs(tau[:, :3]).max() < 1e-3 and np.abs(tau[:, 3:6]).max() < 1e-3
