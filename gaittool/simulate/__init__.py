"""Synthetic gait sessions with ground truth (``gaittool simulate``; docs/simulate.md).

Axis 0 is the frame; SI units; canonical lab frame (Z up, X forward, Y left).
"""
from __future__ import annotations

from gaittool.simulate.effects import Effects
from gaittool.simulate.gait import PRESETS, GaitPattern, make_pattern
from gaittool.simulate.motion import Stride, build_stride
from gaittool.simulate.session import SessionSpec, simulate_session, true_joint_centres
from gaittool.simulate.subject import Subject, make_subject

__all__ = ["Effects", "GaitPattern", "PRESETS", "SessionSpec", "Stride", "Subject", "build_stride", "make_pattern",
           "make_subject", "simulate_session", "true_joint_centres"]
