"""A bounded check of a C3D file's header and parameter section, before ezc3d allocates anything.

ezc3d trusts the counts it reads: a file cut inside its parameter section, or
with a flipped count, makes it read past the end and allocate without bound
(issue 16: a 612-byte cut of a Qualisys file grew past 6.6 GB). This module
reads the same structures itself, touching at most the bytes the file has, and
refuses any file whose counts do not fit its size.

Layout (C3D.org, *The C3D File Format User Guide*, 2008, ch. 2-3), all 16-bit words:

* header block (512 bytes): byte 0 the first parameter block (1-based), byte 1 0x50;
  word 2 points, word 3 analog values per frame, words 4/5 first/last frame,
  words 7-8 the scale (float; < 0 means float data), word 9 the first data block,
  word 10 analog samples per frame;
* parameter section: 4 bytes (byte 2 the number of 512-byte blocks, byte 3 the
  processor: 84 Intel, 85 DEC, 86 MIPS big-endian), then records
  ``int8 nchar, int8 id, name, int16 offset`` (id < 0 a group, > 0 a parameter of
  group -id); a parameter continues ``int8 type`` (-1 char, 1 byte, 2 int16, 4 float),
  ``int8 ndims``, ``ndims`` bytes of dimensions, then the data. A record with
  nchar 0 or offset 0 ends the section;
* data: from block word 9, each frame holds ``points x 4`` values then the analog
  values, 2 bytes each (integers) or 4 (floats).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaittool.errors import InputError

_BLOCK = 512
_PROCESSORS = {84: "<", 85: "<", 86: ">"}
_MAX_DIMS = 7
"""Most dimensions a C3D parameter may have (C3D user guide, ch. 3); ezc3d spins on more."""
_MAX_RECORDS = 10_000
"""More parameter records than any capture system writes: a corrupt section, not a file."""


@dataclass(frozen=True)
class C3DLayout:
    """The counts of a C3D file that decide what a reader allocates."""

    n_points: int
    analog_per_frame: int
    n_frames: int
    data_start: int
    is_float: bool
    point_rate: float
    analog_rate: float
    analog_used: int
    processor: int = 84
    """84 Intel, 85 DEC, 86 MIPS (byte 4 of the parameter section)."""
    point_scale: float = -1.0
    """POINT:SCALE (the header's where the parameter is absent): < 0 float data, else the integer scale."""
    frame_counts: tuple[tuple[int, int, int], ...] = ()
    """(byte offset in the file, C3D type, number of values) of POINT:FRAMES, where the file has it."""

    def data_bytes(self) -> int:
        """Bytes the data section needs: frames x (4 values per point + analog values) x word size."""
        return self.n_frames * (4 * self.n_points + self.analog_per_frame) * (4 if self.is_float else 2)


def _float(raw: bytes, order: str, processor: int) -> float:
    """One 4-byte float in the file's processor format (DEC: word-swapped, value x 4)."""
    if processor == 85:
        a, b = struct.unpack("<2H", raw)
        return struct.unpack("<f", struct.pack("<2H", b, a))[0] / 4.0 if (a or b) else 0.0
    return struct.unpack(order + "f", raw)[0]


def _refuse(path: Path, problem: str) -> InputError:
    return InputError(path, f"is truncated or corrupt: {problem}",
                      "copy the file again or re-export the trial from the capture software")


def read_c3d_layout(path: str | Path) -> C3DLayout:
    """Read and check a C3D file's header and parameter counts against its size.

    Reads the 512-byte header and the parameter section only (bounded by the file
    size and by :data:`_MAX_RECORDS` records), so it takes milliseconds and a few
    kilobytes whatever the file claims.

    Raises
    ------
    InputError
        Not a C3D file; parameter section past the end of the file; a parameter
        record running outside the section; POINT:USED or ANALOG:USED disagreeing
        with the header; a data section that needs more bytes than the file has.
    """
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(_BLOCK)
        if len(head) < _BLOCK or head[1] != 0x50:
            raise InputError(path, "is not a C3D file (its header lacks the C3D signature)",
                             "check that you picked the right file, or re-export it as C3D")
        start = (head[0] - 1) * _BLOCK
        if head[0] < 2 or start + 4 > size:
            raise _refuse(path, f"its parameter section starts at byte {start}, past its {size} bytes")
        fh.seek(start)
        first4 = fh.read(4)
        n_blocks, processor = first4[2], first4[3]
        if processor not in _PROCESSORS:
            raise _refuse(path, f"its parameter section names processor type {processor}, not 84, 85 or 86")
        end = start + n_blocks * _BLOCK
        if n_blocks == 0 or end > size:
            raise _refuse(path, f"its parameter section of {n_blocks} blocks ends at byte {end}, "
                                f"past its {size} bytes")
        section = first4 + fh.read(end - start - 4)
    order = _PROCESSORS[processor]
    params = _parameters(section, order, processor, path)

    n_points, analog_per_frame, first, last = struct.unpack(order + "4H", head[2:10])
    scale = _float(head[12:16], order, processor)
    data_start = struct.unpack(order + "H", head[16:18])[0]
    point_rate = _float(head[20:24], order, processor)
    n_frames = last - first + 1 if last >= first else 0
    frames = _first(params, "POINT", "FRAMES")
    if last == 0xFFFF:  # > 65535 frames: the header word is saturated (C3D.org, "The C3D frame count")
        end_field = params.get(("TRIAL", "ACTUAL_END_FIELD"))
        if end_field is not None and end_field.values is not None and len(end_field.values) >= 2:
            words = end_field.values[:2].astype(np.int64) & 0xFFFF  # two unsigned 16-bit words, low first
            n_frames = max(n_frames, int(words[0] + 65536 * words[1]) - first + 1)
        if frames is not None:
            n_frames = max(n_frames, int(frames))
    scale = _first(params, "POINT", "SCALE", scale)
    used = _first(params, "POINT", "USED")
    if used is not None and int(used) != n_points:
        raise _refuse(path, f"its header has {n_points} points but POINT:USED says {int(used)}")
    ds = _first(params, "POINT", "DATA_START")
    if ds is not None and int(ds) != data_start:
        raise _refuse(path, f"its header starts the data at block {data_start} but POINT:DATA_START says {int(ds)}")
    analog_used = int(_first(params, "ANALOG", "USED", 0))
    if analog_used < 0 or (analog_used and analog_per_frame % analog_used) or (analog_per_frame and not analog_used):
        raise _refuse(path, f"its header has {analog_per_frame} analog values a frame, "
                            f"not a multiple of ANALOG:USED {analog_used}")
    if analog_used:
        for name, need in (("SCALE", analog_used), ("OFFSET", analog_used), ("GEN_SCALE", 1)):
            param = params.get(("ANALOG", name))
            if param is None or param.type == -1 or param.count < need:
                have = "none" if param is None else "text" if param.type == -1 else f"{param.count} values"
                raise _refuse(path, f"ANALOG:{name} has {have} for {analog_used} analog channels")
    for group, name in (("POINT", "USED"), ("ANALOG", "USED"), ("POINT", "RATE"), ("ANALOG", "RATE"),
                        ("POINT", "SCALE"), ("POINT", "FRAMES"), ("EVENT", "USED"), ("FORCE_PLATFORM", "USED")):
        param = params.get((group, name))
        if param is not None and (param.type == -1 or param.count < 1):
            raise _refuse(path, f"{group}:{name} holds no number")
    analog_rate = float(_first(params, "ANALOG", "RATE", 0.0))
    point_rate = float(_first(params, "POINT", "RATE", point_rate))
    for what, rate in (("POINT:RATE", point_rate), ("ANALOG:RATE", analog_rate)):
        if not (np.isfinite(rate) and 0 <= rate <= 1e6):
            raise _refuse(path, f"its {what} is {rate:g} Hz")
    if analog_used and analog_rate > 0 and point_rate > 0:
        per_frame = analog_per_frame // analog_used
        if abs(analog_rate - per_frame * point_rate) > 0.01 * analog_rate:
            raise _refuse(path, f"its {analog_per_frame} analog values a frame make {per_frame} samples of "
                                f"{analog_used} channels (ANALOG:USED), which at {point_rate:g} Hz is not its "
                                f"ANALOG:RATE {analog_rate:g} Hz")
    layout = C3DLayout(n_points=n_points, analog_per_frame=analog_per_frame, n_frames=n_frames,
                       data_start=data_start, is_float=scale < 0, point_rate=point_rate,
                       analog_rate=analog_rate, analog_used=analog_used, processor=processor,
                       point_scale=float(scale),
                       frame_counts=tuple((start + q.at, q.type, q.count) for key in
                                          (("POINT", "FRAMES"),)
                                          if (q := params.get(key)) is not None and q.type in (1, 2, 4)))
    if n_frames and data_start * _BLOCK <= end:
        raise _refuse(path, f"its data start block {data_start} lies inside its parameter section")
    need = (data_start - 1) * _BLOCK + layout.data_bytes()
    if n_frames and need > size:
        raise InputError(path, f"is truncated: it has {size} bytes where its header promises {need}",
                         "copy the file again or re-export the trial from the capture software")
    return layout


@dataclass(frozen=True)
class _Param:
    type: int
    dims: tuple[int, ...]
    values: np.ndarray | None  # numeric values of small parameters (<= 16 values), else None
    at: int = -1  # byte offset of the data in the parameter section

    @property
    def count(self) -> int:
        return int(np.prod(self.dims, dtype=np.int64)) if self.dims else 1


def _parameters(section: bytes, order: str, processor: int, path: Path) -> dict[tuple[str, str], _Param]:
    """Walk the parameter records within ``section``: ``{(group, name): _Param}``.

    Each record's content (type, dimensions, data, description) must end before the
    record its offset points to, as ezc3d requires, and every record must lie in the section.
    """
    groups: dict[int, str] = {}
    pending: list[tuple[int, str, _Param]] = []
    pos, n = 4, len(section)
    for _ in range(_MAX_RECORDS):
        if pos + 2 > n:
            return _resolve(groups, pending)  # the section ends without a terminating record
        nchar, gid = struct.unpack("bb", section[pos:pos + 2])
        if nchar == 0:
            return _resolve(groups, pending)
        name_end = pos + 2 + abs(nchar)
        if name_end + 2 > n:
            raise _refuse(path, f"a parameter name at byte {pos} runs past its parameter section")
        name = section[pos + 2:name_end].decode("latin-1").strip().upper()
        offset = struct.unpack(order + "h", section[name_end:name_end + 2])[0]
        nxt = name_end + offset if offset else n
        if offset < 0 or nxt <= pos or nxt > n:
            raise _refuse(path, f"the parameter record after {name} points outside its parameter section")
        body = name_end + 2
        if gid > 0:
            if body + 2 > nxt:
                raise _refuse(path, f"parameter {name} runs past its record")
            typ, ndims = struct.unpack("bb", section[body:body + 2])
            if typ not in (-1, 1, 2, 4) or not 0 <= ndims <= _MAX_DIMS or (typ == -1 and ndims == 0):
                raise _refuse(path, f"parameter {name} has data type {typ} and {ndims} dimensions")
            dims = tuple(section[body + 2:body + 2 + ndims])
            param = _Param(typ, dims, None, body + 2 + ndims)
            data = body + 2 + ndims
            end = data + abs(typ) * param.count
            if len(dims) < ndims or end + 1 > nxt or end + 1 + section[end] > nxt:
                raise _refuse(path, f"parameter {name} ({'x'.join(map(str, dims)) or 'scalar'} values) "
                                    "runs past its record")
            if typ in (2, 4) and param.count <= 16:
                raw = section[data:end]
                if typ == 2:
                    vals = np.array(struct.unpack(f"{order}{param.count}h", raw), dtype=float)
                else:
                    vals = np.array([_float(raw[4 * k:4 * k + 4], order, processor) for k in range(param.count)])
                param = _Param(typ, dims, vals, data)
            pending.append((gid, name, param))
        elif gid < 0:
            if body + 1 > nxt or body + 1 + section[body] > nxt:
                raise _refuse(path, f"group {name} runs past its record")
            groups[-gid] = name
        if offset == 0:
            return _resolve(groups, pending)
        pos = nxt
    raise _refuse(path, f"its parameter section holds more than {_MAX_RECORDS} records")


def _first(params: dict, group: str, name: str, default=None):
    """First numeric value of a parameter, or ``default`` where it is absent, empty or not numeric."""
    param = params.get((group, name))
    if param is None or param.values is None or not len(param.values):
        return default
    return float(param.values[0])


def _resolve(groups: dict[int, str], pending) -> dict[tuple[str, str], _Param]:
    return {(groups.get(gid, ""), name): param for gid, name, param in pending}
