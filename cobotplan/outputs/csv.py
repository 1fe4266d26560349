"""Trajectory CSV (program-format.md, 'Trajectory CSV').

:func:`csv_text` with the default options writes the format's CSV exactly:
``t,cart,<joints>`` (``t,cart_x,cart_y,<joints>`` with two cart axes), SI units (s, m,
rad). Two options extend it for controllers:

``units="deg"``
    Joints in degrees and every cart axis in millimetres; every column but ``t`` (still in
    seconds) names its unit: ``t,cart_mm,shoulder_pan_joint_deg,...,wrist_3_joint_deg``
    (``t,cart_x_mm,cart_y_mm,...`` with two cart axes).
``velocities``
    Appends one column per axis, after all the position columns, named after the
    position column it differentiates plus ``_vel``, in that column's unit per second:
    ``cart_vel`` (``cart_x_vel``, ``cart_y_vel``) [m/s] and ``<joint>_vel`` [rad/s] in SI;
    ``cart_mm_vel`` (``cart_x_mm_vel``, ``cart_y_mm_vel``) [mm/s] and ``<joint>_deg_vel``
    [deg/s] with ``units="deg"``. ``True`` computes them from the
    rows (:func:`numpy.gradient` with the row times: second-order central differences
    inside, one-sided at the first and last row, so a row next to an identical row
    gives exactly 0, and -0.0 is written 0); an array (N, axes + 6) [m/s, rad/s] writes those instead,
    e.g. the exact derivatives of the plan at a rate (``velocities=True``).

Numbers are written with :data:`NUMBER` (``%.12g``; t with more digits where rows would be closer
than it tells apart: :func:`time_digits`), :data:`CHUNK_ROWS` rows at a time, so
that a million rows go to the file as they are formatted (:func:`csv_chunks`, and
:meth:`cobotplan.outputs.files.Staging.text`).
The text is made by numpy a block at a time (:func:`format_rows`), the same characters as
Python's ``%`` formatting, which writes the few numbers the vectorised path leaves to it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ..options import Units

if TYPE_CHECKING:
    from ..plan import Trajectory

UNITS = tuple(u.value for u in Units)


#: Format of every number: 12 significant digits (1e-12 relative, far below any drive's resolution),
#: so a value taught with at most 12 significant digits is written exactly.
NUMBER = "%.12g"
#: The largest relative difference [-] between a number and its text in :data:`NUMBER`.
NUMBER_RELATIVE_ERROR = 5e-12
#: Rows formatted at a time (bounds the text held in memory).
CHUNK_ROWS = 20_000
#: Numbers :func:`format_rows` formats in one vectorised pass (its temporaries stay in the cache).
FORMAT_NUMBERS = 1 << 15


def csv_chunks(traj: Trajectory, velocities: bool | np.ndarray = False, units: str = "si",
               chunk_rows: int = CHUNK_ROWS) -> Iterator[str]:
    """The CSV as consecutive pieces of text: the header line, then :data:`CHUNK_ROWS` rows at a time.

    Args:
        traj: The rows.
        velocities: False (default: no velocity columns), True (finite differences of
            the rows) or an (N, axes + 6) array of velocities [m/s, rad/s] to write.
        units: ``si`` (default: s, m, rad) or ``deg`` (s, mm, deg); see the module docstring.

    Raises:
        ValueError: unknown ``units``, or a velocity array of the wrong shape (before any text).
    """
    if units not in UNITS:
        raise ValueError(f"unknown units '{units}' (use {' or '.join(UNITS)})")
    joints = np.asarray(traj.joints, dtype=float)
    names = [*traj.cart_names, *traj.joint_names]
    if units == "deg":
        names = [*(f"{n}_mm" for n in traj.cart_names), *(f"{n}_deg" for n in traj.joint_names)]
    header = ["t", *names]
    rates = None
    if velocities is not False:
        if velocities is True:
            rates = _gradient(traj)
        else:
            rates = np.asarray(velocities, dtype=float)
            if rates.shape != joints.shape:
                raise ValueError(f"velocities must have the rows' shape {joints.shape}, got {rates.shape}")
        header += [f"{n}_vel" for n in names]
    scale = None
    if units == "deg":
        scale = np.concatenate((np.full(traj.axes, 1000.0), np.full(joints.shape[1] - traj.axes, 180.0 / np.pi)))
    return _chunks(header, np.asarray(traj.times, dtype=float), joints, rates, scale, chunk_rows)


def format_rows(table: np.ndarray) -> str:
    """CSV lines of a table (N, columns) of numbers, each written with :data:`NUMBER` (-0.0 as 0)."""
    table = np.asarray(table, dtype=float) + 0.0  # + 0.0: -0.0 is written 0
    if table.size == 0:
        return "\n" * len(table)
    seps = np.full(table.shape[1], ord(","), np.uint8)
    seps[-1] = ord("\n")
    rows = max(1, FORMAT_NUMBERS // table.shape[1])
    block = np.tile(seps, min(rows, len(table)))
    return b"".join(_format_g12(table[a:a + rows].ravel(), block[:table[a:a + rows].size])
                    for a in range(0, len(table), rows)).decode("ascii")


def _format_percent(values: np.ndarray, seps: np.ndarray) -> bytes:
    """Each value written with :data:`NUMBER` by Python, followed by its separator byte."""
    parts = [NUMBER % v + chr(c) for v, c in zip(values.tolist(), seps.tolist())]
    return "".join(parts).encode("ascii")


#: Significant digits of :data:`NUMBER`, which :func:`_format_g12` writes without Python's formatting.
_DIGITS = 12
#: Decimal exponents E (of the leading digit) it formats itself: 10^(11 - E) or 10^(E - 11) is an
#: exact double there, so the value scaled to 12 integer digits is off by at most half an ulp.
_EXPONENTS = (-11, 33)
#: A scaled value this close to a half [units of the 12th digit] goes to Python (more than the
#: scaling's error: its rounding is then unambiguous); exact ties are among them.
_HALF_MARGIN = 2.0 ** -11
_POW10 = 10.0 ** np.arange(23)


@cache
def _texts() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Byte tables the vectorised formatter writes with (0 bytes are dropped), built on first use:

    - groups (250_000, 5): row ``((r * 5 + keep) * 2 + point) * 10_000 + g`` is the four digits of
      g (0000..9999) cut to their first ``keep``, with, when r < 4, a slot after digit r that is
      the point if ``point``;
    - heads (10, 6): row ``5 * negative + k`` is the sign, then for k < 4 "0." and k zeros;
    - tails (70, 4): row ``E + 35`` is "e-XX" / "e+XX" for the decimal exponent E, row 0 nothing;
    - zeros (10_000,): the trailing zeros of g (four for 0).
    """
    g = np.arange(10_000)
    digits = (g[:, None] // np.array([1000, 100, 10, 1]) % 10 + ord("0")).astype(np.uint8)
    groups = np.zeros((5, 5, 2, 10_000, 5), np.uint8)
    for keep in range(5):
        kept = digits * (np.arange(4) < keep).astype(np.uint8)
        for r in range(5):
            for point in range(2):
                if r == 4:
                    groups[r, keep, point, :, :4] = kept
                else:
                    groups[r, keep, point, :, :r + 1] = kept[:, :r + 1]
                    groups[r, keep, point, :, r + 1] = ord(".") if point else 0
                    groups[r, keep, point, :, r + 2:] = kept[:, r + 1:]
    heads = np.zeros((10, 6), np.uint8)
    for negative in range(2):
        for k in range(5):
            text = ("-" if negative else "") + ("0." + "0" * k if k < 4 else "")
            heads[5 * negative + k, :len(text)] = list(text.encode())
    tails = np.zeros((70, 4), np.uint8)
    for exponent in range(-34, 35):
        if exponent:
            tails[exponent + 35] = list(f"e{exponent:+03d}".encode())
    zeros = sum((g % 10**k == 0).astype(np.int8) for k in range(1, 5))
    return groups.reshape(-1, 5), heads, tails, zeros


def _format_g12(values: np.ndarray, seps: np.ndarray) -> bytes:
    """``NUMBER % v`` (``%.12g``) of every value (-0.0 already 0) followed by its separator byte
    ``seps``, as ASCII: vectorised, in columns of bytes where an empty byte (0) is dropped.

    Each value is scaled to 12 integer digits D and a decimal exponent E; %g then writes fixed
    notation for -4 <= E < 12, else d.ddde+XX, with trailing zeros (and a bare point) removed.
    The digits are written four at a time from :func:`_texts`. Values outside
    :data:`_EXPONENTS`, not finite, or whose rounding to 12 digits is within :data:`_HALF_MARGIN`
    of a tie are written by Python."""
    if NUMBER != "%.12g":  # the columns below are %.12g's
        return _format_percent(values, seps)
    texts, heads, tails, zeros = _texts()
    a = np.abs(values)
    n = len(a)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        e = np.floor(np.log10(a))  # -inf at 0, NaN at NaN
        fast = (e >= _EXPONENTS[0]) & (e <= _EXPONENTS[1])
        e = np.where(fast, e, 0.0).astype(np.int64)
        d = np.zeros(n)
        todo = None  # first all values, then those whose exponent was one off
        for _ in range(3):  # log10's exponent is off by one at most
            part = slice(None) if todo is None else todo
            ee, aa = e[part], a[part]
            up = 11 - ee
            y = np.where(up >= 0, aa * _POW10[np.clip(up, 0, 22)], aa / _POW10[np.clip(-up, 0, 22)])
            r = np.rint(y)
            off = (y < 1e11) | (r > 1e12)  # E one too large, one too small
            carry = r == 1e12  # rounds up to the next power of ten
            r[carry] = 1e11
            tie = ~off & (np.abs(y - np.floor(y) - 0.5) <= _HALF_MARGIN)
            d[part] = r
            e[part] = ee + carry - (y < 1e11) + (r > 1e12)
            if todo is None:
                fast &= ~tie
                todo = np.flatnonzero(fast & off)
            else:
                fast[todo[tie]] = False
                todo = todo[off]
            fast[todo] &= (e[todo] >= _EXPONENTS[0]) & (e[todo] <= _EXPONENTS[1])
            if not todo.size:
                break
    fast[todo] = False
    zero = a == 0.0  # written "0": D = 0, E = 0
    fast |= zero
    d = np.where(fast & ~zero, d, 0.0).astype(np.int64)
    e = np.where(fast & ~zero, e, 0).astype(np.int32)

    groups = [(d // 100_000_000).astype(np.int32), (d // 10_000 % 10_000).astype(np.int32),
              (d % 10_000).astype(np.int32)]
    trailing = np.where(groups[2] != 0, zeros[groups[2]],
                        np.where(groups[1] != 0, 4 + zeros[groups[1]], 8 + zeros[groups[0]]))
    significant = np.maximum(_DIGITS - trailing, 1)
    fixed = (e >= -4) & (e < _DIGITS)
    small = fixed & (e < 0)  # 0.000ddd: "0." and -E - 1 zeros before the digits
    point = np.where(fixed, np.where(small, -8, e), 0)  # the digit the point follows (-8: none)
    written = np.maximum(significant, point + 1)
    shown = (significant > point + 1) & ~small
    exponential = ~fixed
    head = 5 * (values < 0) + np.where(small, -e - 1, 4)
    pieces = [np.take(heads, head, axis=0)]
    for k, g in enumerate(groups):
        r = point - 4 * k
        r = np.where((r >= 0) & (r <= 3), r, 4)
        keep = np.clip(written - 4 * k, 0, 4)
        pieces.append(np.take(texts, ((r * 5 + keep) * 2 + shown) * 10_000 + g, axis=0))
    if exponential.any():
        pieces.append(np.take(tails, np.where(exponential, e + 35, 0), axis=0))
    pieces.append(seps[:, None])
    table = np.concatenate(pieces, axis=1)
    # Python's text in the row (22 bytes or more: the longest %.12g text is 19 characters)
    for i, v in zip(np.flatnonzero(~fast).tolist(), values[~fast].tolist()):
        word = (NUMBER % v).encode("ascii")
        table[i, :-1] = 0
        table[i, :len(word)] = np.frombuffer(word, np.uint8)
    return table.tobytes().translate(None, b"\0")


#: Significant digits that write any double exactly.
EXACT_DIGITS = 17
#: Largest ratio of the latest time to the least row spacing that :data:`NUMBER` writes apart (with
#: ten units of its last digit between rows); beyond it t gets more digits (:func:`time_digits`).
TIME_SPAN_RATIO = 1e10


def time_digits(times: np.ndarray) -> int:
    """Significant digits that write every row time apart: 12 (:data:`NUMBER`) unless the rows are
    closer than ten units of the 12th digit of the latest time (a 1e-6 s step at t = 2e6 s), then
    up to :data:`EXACT_DIGITS`."""
    if len(times) < 2:
        return _DIGITS
    ratio = float(np.max(np.abs(times))) / float(np.min(np.diff(times)))
    if not ratio > TIME_SPAN_RATIO:
        return _DIGITS
    return min(EXACT_DIGITS, _DIGITS + math.ceil(math.log10(ratio / TIME_SPAN_RATIO)))


def format_timed(times: np.ndarray, columns: np.ndarray, digits: int | None = None) -> str:
    """CSV lines of ``times`` [s] then ``columns`` (N, k): t with ``digits`` significant digits
    (default :func:`time_digits` of ``times``), the rest with :data:`NUMBER`."""
    digits = time_digits(times) if digits is None else digits
    if digits == _DIGITS:
        return format_rows(np.column_stack([times, columns]))
    rest = format_rows(columns).splitlines(keepends=True)
    return "".join(f"{t + 0.0:.{digits}g},{line}" for t, line in zip(np.asarray(times).tolist(), rest))


def _chunks(header: list[str], times: np.ndarray, joints: np.ndarray, rates: np.ndarray | None,
            scale: np.ndarray | None, chunk_rows: int) -> Iterator[str]:
    yield ",".join(header) + "\n"
    digits = time_digits(times)
    for a in range(0, len(times), chunk_rows):
        columns = [joints[a:a + chunk_rows]] + ([] if rates is None else [rates[a:a + chunk_rows]])
        if scale is not None:
            columns = [c * scale for c in columns]
        yield format_timed(times[a:a + chunk_rows], np.column_stack(columns), digits)


def csv_text(traj: Trajectory, velocities: bool | np.ndarray = False, units: str = "si") -> str:
    """The whole CSV as one string (:func:`csv_chunks` joined)."""
    return "".join(csv_chunks(traj, velocities, units))


def _gradient(traj: Trajectory) -> np.ndarray:
    """d(rows)/dt by :func:`numpy.gradient` on the row times (one row: zeros)."""
    if len(traj.times) < 2:
        return np.zeros_like(traj.joints, dtype=float)
    return np.gradient(np.asarray(traj.joints, dtype=float), np.asarray(traj.times, dtype=float), axis=0)
