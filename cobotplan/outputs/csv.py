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
    line = ",".join([NUMBER] * table.shape[1]) + "\n"
    return (line * len(table)) % tuple(table.ravel().tolist())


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
