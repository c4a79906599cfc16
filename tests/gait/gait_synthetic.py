"""Analytic walking trials with known events and spatio-temporal parameters (test and benchmark helper).

Model: each marker point (heel, MT2) rests on its footprint while it is in contact and moves
to the next footprint in swing along x(s) = x_k + L I_s(5/4, 5/4), I the regularised
incomplete beta function (speed proportional to s^1/4 (1-s)^1/4: it leaves and reaches the
ground quickly, as heels and toes do), lifting by h sin^2(pi s). The pelvis advances at the
walking speed v with a 2-per-stride speed ripple. Heel contact runs from heel strike to heel
off (35 % of the stride after it), the toe's from foot flat (8 %) to toe off. The right side
leads; the left heel strike comes ``left_offset`` strides after the right one, so the two
step lengths and step times differ. The treadmill trial is the same motion seen from a frame
moving with the belt (x_lab = x_ground - v_belt t).

Truth (stride T, speed v, stride length L = v T, offset d = left_offset):
right step time (L HS -> R HS) = (1 - d) T, left step time = d T; right step length (1 - d) L,
left step length d L; step width = the feet's lateral distance; stance = stance_frac T per side.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import betainc

from gaittool.io.trial import Event, Trial
from gaittool.data import GroundReactions


@dataclass(frozen=True)
class Truth:
    events: tuple
    stride_time: float
    speed: float
    stride_length: float
    step_time: dict
    step_length: dict
    step_width: float
    stance_frac: dict
    double_support_frac: dict
    fpa_deg: dict
    first_hs: dict


def _point(t, *, t_contact0, contact_len, period, x0, length, y, z0, lift):
    """(T, 3) trajectory of a point with contact [t_contact0 + k period, + contact_len) and swing in between."""
    u = (t - t_contact0) / period
    k = np.floor(u)
    ph = u - k                                   # phase in [0, 1) from the contact start
    c = contact_len / period
    swing = ph >= c
    s = np.where(swing, (ph - c) / (1 - c), 0.0)
    x = x0 + k * length + np.where(swing, length * betainc(1.25, 1.25, s), 0.0)
    z = z0 + np.where(swing, lift * np.sin(np.pi * s) ** 2, 0.0)
    return np.column_stack([x, np.full_like(t, y), z])


def walking_trial(*, rate=100.0, duration=8.0, stride_time=1.1, speed=1.25, left_offset=0.52,
                  stance_frac=(0.60, 0.62), step_width=0.16, fpa_deg=(-6.0, -9.0), treadmill=False,
                  t_first=0.23, plates=(), invalid_plates=(), noise_mm=0.0, seed=0,
                  drop_markers=()) -> tuple[Trial, GroundReactions | None, Truth]:
    """A synthetic trial, its plate loads (or None) and its truth.

    stance_frac, fpa_deg : (right, left). plates : footprint indices ("R", k) / ("L", k) that
    land on a force plate (one plate each); invalid_plates : plate indices whose contact is
    listed as invalid. t_first : time of the first right heel strike (s).
    """
    T = int(round(duration * rate))
    t = np.arange(T) / rate
    L = speed * stride_time
    foot = 0.19                                  # heel -> MT2 distance, m
    heel_off, foot_flat = 0.35, 0.08
    sides = {"R": (t_first, stance_frac[0], -step_width / 2, fpa_deg[0]),
             "L": (t_first + left_offset * stride_time, stance_frac[1], step_width / 2, fpa_deg[1])}
    markers = {}
    events = []
    first_hs = {}
    for s, (hs0, st, y, fpa) in sides.items():
        ang = np.radians(fpa) * (1 if s == "R" else -1)   # medial positive: +y for the right foot
        hs0 = hs0 - stride_time * np.ceil(hs0 / stride_time)   # contact phase origin before t = 0
        first_hs[s] = hs0 + stride_time * np.ceil((0 - hs0) / stride_time)
        x0 = speed * hs0                          # footprints where the pelvis is at the strike: steps = v x step time
        markers[f"{s}HEE"] = _point(t, t_contact0=hs0, contact_len=heel_off * stride_time, period=stride_time,
                                    x0=x0, length=L, y=y, z0=0.03, lift=0.12)
        markers[f"{s}MT2"] = _point(t, t_contact0=hs0 + foot_flat * stride_time,
                                    contact_len=(st - foot_flat) * stride_time, period=stride_time,
                                    x0=x0 + foot * np.cos(ang), length=L, y=y + foot * np.sin(ang), z0=0.02, lift=0.08)
        markers[f"{s}MT5"] = markers[f"{s}MT2"] + np.array([-0.02, 0.04 if s == "L" else -0.04, 0.0])
        for tk in hs0 + np.arange(int(duration / stride_time) + 3) * stride_time:
            if 0 <= tk <= t[-1]:
                events.append(Event("Foot Strike", s, float(tk), "simulated"))
            if 0 <= tk + st * stride_time <= t[-1]:
                events.append(Event("Foot Off", s, float(tk + st * stride_time), "simulated"))
    # pelvis: centre advancing at the walking speed with a 2-per-stride ripple
    w = 2 * np.pi * 2 / stride_time
    pc = np.column_stack([0.25 + speed * t + 0.008 * np.sin(w * t),
                          0.02 * np.sin(2 * np.pi * t / stride_time), 0.95 + 0.015 * np.cos(w * t)])
    for name, off in (("LASIS", (0.12, 0.12, 0.02)), ("RASIS", (0.12, -0.12, 0.02)),
                      ("LPSIS", (-0.06, 0.05, 0.04)), ("RPSIS", (-0.06, -0.05, 0.04))):
        markers[name] = pc + np.array(off)
    belt = {}
    if treadmill:
        for name in markers:
            markers[name] = markers[name] - np.column_stack([speed * t, np.zeros(T), np.zeros(T)])
        belt = {"belt": np.full(T, speed)}
    rng = np.random.default_rng(seed)
    if noise_mm:
        for name in markers:
            markers[name] = markers[name] + rng.normal(0, noise_mm / 1000, markers[name].shape)
    for name in drop_markers:
        markers.pop(name)
    trial = Trial(markers=markers, rate=rate, belt_speeds=belt, source="synthetic.c3d")

    grf = None
    if plates:
        P = len(plates)
        force = np.zeros((T, P, 3))
        assign = np.full((T, P), -1, np.int8)
        for p, (s, k) in enumerate(plates):
            hs = first_hs[s] + k * stride_time
            st = sides[s][1] * stride_time
            u = (t - hs) / st
            on = (u > 0) & (u < 1)
            fz = np.where(on, 750 * np.sqrt(np.clip(np.sin(np.pi * u), 0, None)) * (1 + 0.2 * np.sin(3 * np.pi * u)), 0.0)
            force[:, p, 2] = fz + rng.normal(0, 1.5, T)
            assign[on, p] = 0 if s == "R" else 1
        invalid = tuple((p, plates[p][0], 0, T - 1, "two feet on the plate") for p in invalid_plates)
        grf = GroundReactions(force=force, cop=np.full((T, P, 3), np.nan), free_moment=np.zeros((T, P, 3)),
                              plate_names=tuple(f"FP{p + 1}" for p in range(P)), foot_assignment=assign,
                              invalid_contacts=invalid)
    d = left_offset
    ds_r = (stance_frac[1] - (1 - d)) + (stance_frac[0] - d)
    ds_l = (stance_frac[0] - d) + (stance_frac[1] - (1 - d))
    truth = Truth(events=tuple(sorted(events, key=lambda e: e.time)), stride_time=stride_time, speed=speed,
                  stride_length=L, step_time={"R": (1 - d) * stride_time, "L": d * stride_time},
                  step_length={"R": (1 - d) * L, "L": d * L}, step_width=step_width,
                  stance_frac={"R": stance_frac[0], "L": stance_frac[1]},
                  double_support_frac={"R": ds_r, "L": ds_l},
                  fpa_deg={"R": fpa_deg[0], "L": fpa_deg[1]}, first_hs=first_hs)
    return trial, grf, truth
