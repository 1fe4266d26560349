"""Trajectory CSV (program-format.md, 'Trajectory CSV') and atomic file writing.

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

Numbers are written with :data:`NUMBER` (``%.12g``), :data:`CHUNK_ROWS` rows at a time, so
that a million rows go to the file as they are formatted (:func:`csv_chunks`, :func:`write_atomic`).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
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
    return _format_g12(table.ravel(), np.tile(seps, len(table))).decode("ascii")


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
#: Marks a value written by Python in the vectorised text.
_MARK = 1
#: The ASCII digits of 0..9999, four each, and their trailing zeros (four for 0).
_GROUP_TEXT = (np.arange(10_000)[:, None] // np.array([1000, 100, 10, 1]) % 10 + ord("0")).astype(np.uint8)
_GROUP_ZEROS = sum((np.arange(10_000) % 10**k == 0).astype(np.int8) for k in range(1, 5))
_COLUMN = np.arange(_DIGITS + 1)


def _format_g12(values: np.ndarray, seps: np.ndarray) -> bytes:
    """``NUMBER % v`` (``%.12g``) of every value (finite, -0.0 already 0) followed by its separator
    byte ``seps``, as ASCII: vectorised, character columns that are filled or left empty.

    Each value is scaled to 12 integer digits D and a decimal exponent E; %g then writes fixed
    notation for -4 <= E < 12, else d.ddde+XX, with trailing zeros (and a bare point) removed.
    Values outside :data:`_EXPONENTS`, not finite, or whose rounding to 12 digits is within
    :data:`_HALF_MARGIN` of a tie are written by Python."""
    if NUMBER != "%.12g":  # the columns below are %.12g's
        return _format_percent(values, seps)
    a = np.abs(values)
    n = len(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.floor(np.log10(a))
    zero = a == 0.0
    fast = np.isfinite(e) & (e >= _EXPONENTS[0]) & (e <= _EXPONENTS[1])
    e = np.where(fast, e, 0.0).astype(np.int64)
    d = np.zeros(n, np.int64)
    todo = np.flatnonzero(fast)
    for _ in range(3):  # log10's exponent is off by one at most
        if not todo.size:
            break
        up = 11 - e[todo]
        with np.errstate(over="ignore"):
            y = np.where(up >= 0, a[todo] * _POW10[np.clip(up, 0, 22)], a[todo] / _POW10[np.clip(-up, 0, 22)])
        r = np.rint(y)
        below, above = y < 1e11, r > 1e12  # E one too large, one too small
        carry = r == 1e12  # rounds up to the next power of ten
        r[carry] = 1e11
        e[todo[carry]] += 1
        d[todo] = r.astype(np.int64)
        fast[todo[~(below | above) & (np.abs(y - np.floor(y) - 0.5) <= _HALF_MARGIN)]] = False
        e[todo[below]] -= 1
        e[todo[above]] += 1
        todo = todo[below | above]
        fast[todo] &= (e[todo] >= _EXPONENTS[0]) & (e[todo] <= _EXPONENTS[1])
    fast[todo] = False
    fast |= zero
    d[zero], e[zero] = 0, 0
    slow = np.flatnonzero(~fast)
    d[slow], e[slow] = 0, 0

    # the 12 digits (ASCII), most significant first, and how many remain without trailing zeros
    groups = (d // 100_000_000, (d // 10_000) % 10_000, d % 10_000)
    digits = np.empty((n, _DIGITS), np.uint8)
    for i, g in enumerate(groups):
        digits[:, 4 * i:4 * i + 4] = _GROUP_TEXT[g]
    g0, g1, g2 = (_GROUP_ZEROS[g] for g in groups)
    trailing = np.where(groups[2] != 0, g2, np.where(groups[1] != 0, 4 + g1, 8 + g0))
    significant = np.maximum(_DIGITS - trailing, 1)
    fixed = (e >= -4) & (e < _DIGITS)
    small = fixed & (e < 0)  # 0.000ddd: "0." and -E - 1 zeros before the digits
    # the point follows digit `point` (-2: none among the digits, as for 0.000ddd)
    point = np.where(fixed, np.where(small, -2, e), 0)
    kept = np.where(_COLUMN[:_DIGITS] < np.maximum(significant, point + 1)[:, None], digits, 0)
    dot = np.where(significant > point + 1, ord("."), 0).astype(np.uint8)[:, None]
    spread = np.zeros((n, _DIGITS + 1), np.uint8)  # the digits with the point among them
    spread[:, :_DIGITS] = kept
    after = np.zeros((n, _DIGITS + 1), np.uint8)
    after[:, 1:] = kept
    j, at = _COLUMN[None, :], point[:, None]
    spread = np.where(j <= at, spread, np.where(j == at + 1, dot, after))
    columns: list[np.ndarray] = []
    negative = values < 0
    if negative.any():
        columns.append(np.where(negative, ord("-"), 0).astype(np.uint8)[:, None])
    if small.any():
        prefix = np.zeros((n, 5), np.uint8)
        prefix[small, :2] = (ord("0"), ord("."))
        prefix[:, 2:] = np.where(small[:, None] & (-e[:, None] > _COLUMN[None, 1:4]), ord("0"), 0)
        columns.append(prefix)
    columns.append(spread)
    exponential = ~fixed
    if exponential.any():
        tail = np.zeros((n, 4), np.uint8)
        x = np.flatnonzero(exponential)
        tail[x, 0] = ord("e")
        tail[x, 1] = np.where(e[x] < 0, ord("-"), ord("+"))
        tail[x, 2] = np.abs(e[x]) // 10 + ord("0")
        tail[x, 3] = np.abs(e[x]) % 10 + ord("0")
        columns.append(tail)
    columns.append(seps[:, None])
    table = np.concatenate(columns, axis=1)
    table[slow, :-1] = 0
    table[slow, 0] = _MARK
    text = table.tobytes().translate(None, b"\0")
    if not slow.size:
        return text
    pieces = text.split(bytes([_MARK]))
    fallback = [(NUMBER % v).encode("ascii") for v in values[slow].tolist()]
    out = [pieces[0]]
    for word, piece in zip(fallback, pieces[1:]):
        out += [word, piece]
    return b"".join(out)


def _chunks(header: list[str], times: np.ndarray, joints: np.ndarray, rates: np.ndarray | None,
            scale: np.ndarray | None, chunk_rows: int) -> Iterator[str]:
    yield ",".join(header) + "\n"
    for a in range(0, len(times), chunk_rows):
        columns = [joints[a:a + chunk_rows]] + ([] if rates is None else [rates[a:a + chunk_rows]])
        if scale is not None:
            columns = [c * scale for c in columns]
        yield format_rows(np.column_stack([times[a:a + chunk_rows], *columns]))


def csv_text(traj: Trajectory, velocities: bool | np.ndarray = False, units: str = "si") -> str:
    """The whole CSV as one string (:func:`csv_chunks` joined)."""
    return "".join(csv_chunks(traj, velocities, units))


def _gradient(traj: Trajectory) -> np.ndarray:
    """d(rows)/dt by :func:`numpy.gradient` on the row times (one row: zeros)."""
    if len(traj.times) < 2:
        return np.zeros_like(traj.joints, dtype=float)
    return np.gradient(np.asarray(traj.joints, dtype=float), np.asarray(traj.times, dtype=float), axis=0)


def _umask() -> int:
    """The process umask, read without changing it where Linux tells it (/proc)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: Characters written at a time by :func:`write_atomic` (progress is reported per chunk).
WRITE_CHUNK = 1 << 22


def write_atomic(path: Path, text: str | Iterable[str], progress=None, total: int | None = None) -> None:
    """Write ``text`` to ``path`` all or nothing: a string, or its pieces as they are made.

    ``progress(done, total)`` is called per piece written: characters of a string, pieces of an
    iterable (``total`` of them, when given). A temporary file in the same folder is written,
    flushed to disk and renamed over the target; on any failure (of the writing or of making
    the pieces) it is removed and the target is untouched.

    Raises:
        OSError: the folder is missing or not writable (the caller reports it).
    """
    size: int | None
    count: list[int] | None  # characters written after each piece
    if isinstance(text, str):
        pieces: Iterable[str] = (text[a:a + WRITE_CHUNK] for a in range(0, len(text), WRITE_CHUNK))
        size = len(text)
        count = [min(a + WRITE_CHUNK, size) for a in range(0, size, WRITE_CHUNK)]
    else:
        pieces, size, count = text, total, None
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        handle = os.fdopen(fd, "w", encoding="utf-8", newline="")
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    try:
        with handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())  # mkstemp makes 0600; honour the umask
            for i, piece in enumerate(pieces):
                handle.write(piece)
                if progress is not None and size is not None:
                    progress(count[i] if count is not None else min(i + 1, size), size)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
