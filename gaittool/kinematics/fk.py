"""Batched forward kinematics and the analytic marker Jacobian (manual §5.1, eq. 5).

r_i = r_s(q) + R_s(q) p_i for marker i on segment s, all frames at once.
The Jacobian column of a rotational DOF j acting about the world axis w through the point o
is dr_i/dq_j = coef * w x (r_i - o) for markers distal to the joint; a translational DOF
gives dr_i/dq_j = w (e.g. Murray, Li & Sastry 1994, ch. 3).

q : (T, 21) rad | m; rotations R : (T, S, 3, 3) segment -> world; origins o : (T, S, 3) m.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaittool.model.dofs import N_DOF, SEGMENT_NAMES, SEGMENT_PARENT
from gaittool.model.rotations import axis_angle, cross
from gaittool.model.skeleton import Model


@dataclass(frozen=True)
class Poses:
    """Segment poses for T frames, plus what the Jacobian needs.

    R : (T, S, 3, 3); o : (T, S, 3);
    axes : list of (segment, dof, coef, kind, w (T, 3), point (T, 3)) for every DOF operation,
    kind "r" (rotation) or "t" (translation);
    ankle : (T, 2, 3) ankle joint centres (R, L) — the point before the subtalar offset.
    """

    R: np.ndarray
    o: np.ndarray
    axes: list
    ankle: np.ndarray


def forward_kinematics(model: Model, q: np.ndarray) -> Poses:
    """Segment rotations and origins for every frame of q (T, 21) (or one pose (21,))."""
    q = np.atleast_2d(np.asarray(q, float))
    T = q.shape[0]
    S = len(SEGMENT_NAMES)
    R = np.empty((T, S, 3, 3))
    o = np.empty((T, S, 3))
    axes = []
    ankle = np.empty((T, 2, 3))
    for s, parent in enumerate(SEGMENT_PARENT):
        if parent < 0:
            Rs = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
            os_ = np.zeros((T, 3))
        else:
            Rs = R[:, parent].copy()
            os_ = o[:, parent] + Rs @ model.joint_offset[s]
        if SEGMENT_NAMES[s].endswith("Foot"):
            ankle[:, 0 if SEGMENT_NAMES[s][0] == "R" else 1] = os_
        for op in model.ops[s]:
            kind = op[0]
            if kind == "R":
                Rs = Rs @ op[1]
            elif kind == "t":
                os_ = os_ + Rs @ op[1]
            elif kind == "tq":
                w = Rs @ op[1]
                axes.append((s, op[2], 1.0, "t", w, os_.copy()))
                os_ = os_ + w * q[:, op[2], None]
            else:  # "q": rotation by coef * q[dof] about axis of the current frame
                axis, dof, coef = op[1], op[2], op[3]
                w = Rs @ axis
                axes.append((s, dof, coef, "r", w, os_.copy()))
                Rs = Rs @ axis_angle(axis, coef * q[:, dof])
        R[:, s] = Rs
        o[:, s] = os_
    return Poses(R, o, axes, ankle)


def marker_positions(model: Model, q_or_poses) -> np.ndarray:
    """Model marker positions (T, M, 3) in the world frame."""
    P = q_or_poses if isinstance(q_or_poses, Poses) else forward_kinematics(model, q_or_poses)
    seg = model.marker_segment
    return P.o[:, seg] + np.einsum("tmij,mj->tmi", P.R[:, seg], model.marker_local)


def marker_jacobian(model: Model, poses: Poses, markers: np.ndarray | None = None) -> np.ndarray:
    """Analytic Jacobian d(marker)/dq, (T, M, 3, 21).

    ``markers`` are the model marker positions of these poses (computed if not given).
    """
    if markers is None:
        markers = marker_positions(model, poses)
    T, M, _ = markers.shape
    J = np.zeros((T, M, 3, N_DOF))
    for s, dof, coef, kind, w, point in poses.axes:
        idx = model.distal_markers[s]
        if len(idx) == 0:
            continue
        Jd = J[..., dof]  # view (T, M, 3)
        if kind == "t":
            Jd[:, idx] += w[:, None, :]
        else:
            Jd[:, idx] += coef * cross(w[:, None, :], markers[:, idx] - point[:, None, :])
    return J


def joint_centres(model: Model, q_or_poses) -> dict[str, np.ndarray]:
    """Joint centres (T, 3): S1L5, T10T11, RHJC, LHJC, RKJC, LKJC, RAJC, LAJC, RSTJ, LSTJ."""
    P = q_or_poses if isinstance(q_or_poses, Poses) else forward_kinematics(model, q_or_poses)
    ix = {n: i for i, n in enumerate(SEGMENT_NAMES)}
    out = {"S1L5": P.o[:, ix["Abdomen"]], "T10T11": P.o[:, ix["Thorax"]]}
    for side in "RL":
        out[f"{side}HJC"] = P.o[:, ix[f"{side}Femur"]]
        out[f"{side}KJC"] = P.o[:, ix[f"{side}Shank"]]
        out[f"{side}AJC"] = P.ankle[:, 0 if side == "R" else 1]
        out[f"{side}STJ"] = P.o[:, ix[f"{side}Foot"]]
    return out


def segment_com(model: Model, poses: Poses) -> np.ndarray:
    """World centres of mass of the segments, (T, S, 3)."""
    return poses.o + np.einsum("tsij,sj->tsi", poses.R, model.com)
