"""Fixed-point decimal text for long number lists (the .mox ``xs:decimal`` lists, the CSV export).

Each value is written as its nearest multiple of 10^-d, n = rint(x 10^d) (round half to even,
as NumPy's ``rint``), printed as the integer n with a decimal point d digits from its end: no
exponent, at least one digit before the point, a minus sign only when n < 0 (so -0.0001 at
three decimals is ``0.000``, not ``-0.000``). The digits are built for all values at once as a
character matrix: one row per value, one column per character (sign, digits, point, decimals,
separator), right-aligned, then the leading blanks are dropped. A 60 s result (384 channels, 2.3
million numbers) formats about 3.5x faster than Python's ``%`` operator, which formats each value
in turn. Short lists (< 600 values in all) and values whose scaled magnitude reaches 2^46 (7e13)
use Python's ``%.df``. The product x 10^d is rounded in floating point, so a value within 1e-16
relative of a tie may print one unit of the last decimal from Python's correctly rounded ``%.df``.
"""
from __future__ import annotations

import numpy as np

_LIMIT = 2.0 ** 46
"""Largest scaled magnitude formatted here: x 10^d is then within 1/128 of its true value."""
_SMALL = 600
"""Fewer values than this are formatted by Python's ``%`` (the digit matrix's ~30 NumPy calls cost more)."""
_ZERO, _MINUS, _POINT, _SPACE = ord("0"), ord("-"), ord("."), ord(" ")


def format_decimal_lists(arrays, decimals: int) -> list[str]:
    """Space-separated fixed-point text of each array in ``arrays`` (finite values), d = ``decimals``.

    One vectorised pass over all the arrays together, so that many short lists (a channel's
    101-point cycles) cost no more than one long one.
    """
    flat = [np.asarray(a, dtype=float).ravel() for a in arrays]
    text, ends = decimal_text(np.concatenate(flat) if flat else np.empty(0), decimals)
    bounds = np.concatenate(([0], np.cumsum([a.size for a in flat], dtype=np.int64)))
    cuts = ends[bounds].tolist()
    return [text[a:b - 1].decode("ascii") if b > a else "" for a, b in zip(cuts[:-1], cuts[1:])]


def decimal_text(x: np.ndarray, decimals: int) -> tuple[bytes, np.ndarray]:
    """The ASCII text of the (finite) values of ``x``, each followed by one space, and where each
    value's text ends: ``ends`` (n + 1,) from 0, so that values i..j-1 are ``text[ends[i]:ends[j] - 1]``."""
    d = int(decimals)
    x = np.asarray(x, dtype=float).ravel()
    if not x.size:
        return b"", np.zeros(1, dtype=np.int64)
    scaled = np.rint(x * 10.0 ** d)
    top = float(np.abs(scaled).max())
    if x.size < _SMALL or not top < _LIMIT:
        x = np.where(scaled == 0, 0.0, x)                     # no negative zero here either
        values = [f"%.{d}f " % v for v in x.tolist()]
        ends = np.zeros(x.size + 1, dtype=np.int64)
        np.cumsum([len(v) for v in values], out=ends[1:])
        return "".join(values).encode("ascii"), ends
    n = scaled.astype(np.int64)
    negative = n < 0
    magnitude = np.abs(n).astype(np.uint32 if top < 2.0 ** 32 else np.uint64)   # uint32 divides fastest
    width = max(d + 1, len(str(int(top))))                  # digit columns
    point = 1 if d else 0
    whole = width - d
    chars = np.empty((1 + width + point + 1, x.size), dtype=np.uint8)   # transposed: one row per column
    keep = np.ones(chars.shape, dtype=bool)
    chars[0] = _MINUS
    keep[0] = negative
    # characters per value: the sign, the digits from the units on, the point, the space, and each
    # digit left of the units where the number reaches it
    lengths = np.full(x.size, d + 1 + point + 1, dtype=np.uint8)
    lengths += negative
    rest = magnitude
    digit = np.empty_like(magnitude)
    for k in range(width - 1, -1, -1):                      # least significant digit first
        row = 1 + k + (point if k >= whole else 0)
        if k < whole - 1:                                   # rest = n // 10^place: printed where > 0
            np.greater(rest, 0, out=keep[row])
            lengths += keep[row]
        quotient = rest // 10                               # scalar divisor: NumPy's libdivide
        np.multiply(quotient, 10, out=digit)
        np.subtract(rest, digit, out=digit)
        np.add(digit, _ZERO, out=chars[row], casting="unsafe")
        rest = quotient
    if d:
        chars[1 + whole] = _POINT
    chars[-1] = _SPACE
    ends = np.zeros(x.size + 1, dtype=np.int64)
    np.cumsum(lengths, dtype=np.int64, out=ends[1:])
    return chars.T[keep.T].tobytes(), ends
