"""The data section of a C3D file read with NumPy, and its parameters through ezc3d without the data.

ezc3d 1.7 builds an object for every frame, point and analog sample: reading a
1-minute treadmill trial (5.5 MB) raised the process's peak RSS by 62 MB, and a
10-minute one to 583 MB (issue 19). Here the data section is read from the file
in chunks of frames and decoded in whole-array operations; ezc3d parses only a copy of
the header and parameter section followed by a single frame (a few kilobytes), so
the parameters are exactly the ones ezc3d gives.

Layout (C3D.org, *The C3D File Format User Guide*, 2008, ch. 2-4): from block
POINT:DATA_START each frame holds ``POINT:USED`` points of 4 words (x, y, z, then the
residual/camera word), then ``analog samples per frame x ANALOG:USED`` analog values,
sample by sample. Float files (POINT:SCALE < 0) store 4-byte floats, values as
they are; integer files store int16 words, the point coordinates multiplied by
POINT:SCALE. A negative residual word marks an invalid point: x, y, z are NaN, as
ezc3d gives them. Analog values are ``(raw − |ANALOG:OFFSET|) · ANALOG:SCALE ·
ANALOG:GEN_SCALE``, ezc3d's formula (it takes the absolute offset; see docs/io.md).

Only Intel (processor 84) files are decoded here, the files every capture system in
../shared/data writes; DEC (85, a different float format) and MIPS (86, big-endian)
files, and analog data marked ``ANALOG:FORMAT UNSIGNED``, are left to ezc3d
(:func:`decodable` is False).
"""
from __future__ import annotations

import struct
import tempfile
from pathlib import Path

import numpy as np

from gaittool.io.c3d_header import C3DLayout

_BLOCK = 512
_INTEL = 84
CHUNK_FRAMES = 4096
"""Frames read at a time: 3.7 MB for the 1000 Hz treadmill trial (22 points, 14 channels x 10 samples)."""
_FORMAT = {1: "B", 2: "H", 4: "f"}
"""struct format of a numeric C3D parameter type (byte, int16, float)."""


def decodable(layout: C3DLayout, params) -> bool:
    """Whether :func:`read_data` decodes this file (Intel processor, signed analog words)."""
    if layout.processor != _INTEL:
        return False
    fmt = _value(params, "ANALOG", "FORMAT")
    return not (fmt is not None and len(fmt) and str(fmt[0]).strip().upper() == "UNSIGNED")


def parameters_only(path: Path, layout: C3DLayout, load):
    """ezc3d's reading (``load(file)``) of the header and parameters of an Intel C3D, without its data.

    ``load`` gets a temporary copy of the header and parameter section and one frame
    of data, with the header's last frame set to its first and POINT:FRAMES to 1:
    ezc3d reads that one frame instead of all of them (it has no option to skip the
    data; a POINT:FRAMES above 32767, stored as a negative int16, made it crash on
    the copy of a file with 140 analog values a frame). Everything else is as in the file.
    """
    word = 4 if layout.is_float else 2
    frame = word * (4 * layout.n_points + layout.analog_per_frame)
    with open(path, "rb") as fh:
        head = bytearray(fh.read((layout.data_start - 1) * _BLOCK + frame))
    first = struct.unpack_from("<H", head, 6)[0]
    struct.pack_into("<H", head, 8, first)
    for at, typ, count in layout.frame_counts:
        struct.pack_into(f"<{count}{_FORMAT[typ]}", head, at, *([1] * count))
    with tempfile.TemporaryDirectory(prefix="gaittool-c3d-") as tmp:
        copy = Path(tmp) / "parameters.c3d"
        copy.write_bytes(head)
        return load(copy)


def _value(params, group: str, name: str):
    if group not in params or name not in params[group]:
        return None
    return params[group][name]["value"]


def read_data(path: Path, layout: C3DLayout, params) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, T, 3) in file units (NaN where invalid) and analogs (C, T·samples per frame), float64.

    ``params`` is ezc3d's parameter dict (ANALOG:SCALE, OFFSET, GEN_SCALE);
    ``layout`` the checked counts of :func:`~gaittool.io.c3d_header.read_c3d_layout`,
    which guarantee that the data section lies inside the file. The section is read
    :data:`CHUNK_FRAMES` frames at a time into one buffer and decoded straight into the
    float64 outputs, so the reading holds only the outputs and one chunk.
    """
    n, T, apf = layout.n_points, layout.n_frames, layout.analog_per_frame
    channels = layout.analog_used
    per_frame = apf // channels if channels else 0
    xyz = np.empty((n, T, 3))
    analogs = np.empty((channels, T, per_frame))
    invalid = np.empty((n, T), dtype=bool)
    dtype = np.dtype("<f4") if layout.is_float else np.dtype("<i2")
    width = 4 * n + apf
    buffer = np.empty(min(T, CHUNK_FRAMES) * width, dtype=dtype)
    with open(path, "rb") as fh:
        fh.seek((layout.data_start - 1) * _BLOCK)
        for t0 in range(0, T, CHUNK_FRAMES):
            k = min(CHUNK_FRAMES, T - t0)
            words = buffer[: k * width]
            if fh.readinto(memoryview(words).cast("B")) != words.nbytes:
                raise OSError(f"{path} ended inside its data section")  # the layout check rules this out
            words = words.reshape(k, width)
            pts = words[:, : 4 * n].reshape(k, n, 4)
            xyz[:, t0:t0 + k] = pts[:, :, :3].transpose(1, 0, 2)
            invalid[:, t0:t0 + k] = (pts[:, :, 3] < 0).T
            analogs[:, t0:t0 + k] = words[:, 4 * n:].reshape(k, per_frame, channels).transpose(2, 0, 1)
    if not layout.is_float:
        xyz *= float(np.float32(layout.point_scale))
    xyz[invalid] = np.nan
    analogs = analogs.reshape(channels, T * per_frame)
    if channels:
        scale = np.ravel(_value(params, "ANALOG", "SCALE")).astype(np.float64)[:channels]
        offset = np.abs(np.ravel(_value(params, "ANALOG", "OFFSET")).astype(np.float64)[:channels])
        gen = float(np.ravel(_value(params, "ANALOG", "GEN_SCALE"))[0])
        analogs -= offset[:, None]
        analogs *= (scale * gen)[:, None]
    else:
        analogs = np.zeros((0, 0))
    return xyz, analogs
