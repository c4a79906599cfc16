"""gaittool: offline clinical gait analysis with the HBM-Gait model.

Array convention (stated once here and in each module): axis 0 is the frame T,
then the entity (marker, segment, DOF, muscle), then the components; markers
(T, M, 3) in metres, rotations (T, S, 3, 3), q (T, 21) in DESIGN.md's DOF order,
SI units inside (m, s, rad, N, N·m, kg).
"""
from gaittool._version import __version__
from gaittool.errors import GaitError, GaitWarning, InputError, SolveError

__all__ = ["__version__", "GaitError", "GaitWarning", "InputError", "SolveError"]
