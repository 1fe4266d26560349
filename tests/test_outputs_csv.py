"""The trajectory CSV and atomic writing (cobotplan.outputs.csv): 12 significant digits, the header, the
terminator, an atomic write that leaves the target untouched on failure; and the CSV of rows at a rate, with
velocities, in SI and in mm/deg, on one and two cart axes."""

from __future__ import annotations

import csv
import io
import os
import stat
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import PROGRAMS
from hypothesis import given, settings
from hypothesis import strategies as st
from two_axes import planned

from cobotplan.outputs import csv as export
from cobotplan.outputs import files
from cobotplan.outputs.csv import NUMBER_RELATIVE_ERROR, csv_text
from cobotplan.outputs.files import Staging
from cobotplan.plan import Trajectory

UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
             "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _awkward_trajectory(n=60, seed=0) -> Trajectory:
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(1e-3, 0.1, n))
    times[0] = 0.0
    times[1] = 200.0 / 5067  # the paper's step: not a short decimal
    times = np.sort(times)
    joints = rng.normal(scale=3.0, size=(n, 7))
    specials = [0.1 + 0.2, 1.0 / 3.0, np.pi, -np.pi, 5e-324, -1e-300, 1e-5, 1.5e20, 2.0**-1074 * 3,
                np.nextafter(1.0, 2.0), np.nextafter(0.5, 0.0), 123456789.12345679, -0.0, 0.0]
    flat = joints.reshape(-1)
    flat[: len(specials)] = specials
    return Trajectory(times, joints, UR_JOINTS, (0, n - 1))


def _parse(text: str):
    rows = list(csv.reader(io.StringIO(text, newline="")))
    return rows[0], [[float(v) for v in r] for r in rows[1:]], rows[1:]


# -- CSV -------------------------------------------------------------------------------------


def test_csv_header_is_t_cart_then_joint_names():
    traj = _awkward_trajectory()
    header, _, _ = _parse(csv_text(traj))
    assert header == ["t", "cart", *UR_JOINTS]
    assert traj.header == header


def test_csv_numbers_keep_twelve_significant_digits():
    """Every number is written with 12 significant digits: it reads back within half a unit of the
    12th digit (5e-12 relative), -0.0 reads back as 0, and the cells are plain numbers."""
    traj = _awkward_trajectory()
    text = csv_text(traj)
    _, values, raw = _parse(text)
    assert len(values) == len(traj.times)
    for k, row in enumerate(values):
        assert len(row) == 8
        want = np.array([float(traj.times[k]), *map(float, traj.joints[k])])
        np.testing.assert_allclose(row, want, rtol=5e-12, atol=0.0)
        assert all(_bits(v) != _bits(-0.0) for v in row)
    # plain numbers: no spaces, no locale commas, no 'nan'/'inf', '.' as the decimal mark
    for cells in raw:
        for cell in cells:
            assert cell == cell.strip() and cell
            assert "," not in cell and "nan" not in cell.lower() and "inf" not in cell.lower()
            float(cell)


def test_csv_writes_values_taught_with_up_to_twelve_digits_as_taught():
    """A value with at most 12 significant digits is written as it was typed (and read back bit-exact):
    the rows at the waypoints are the taught joints."""
    typed = ["0.5", "-1.235", "-1.7272", "0.7", "-1", "1.5951", "-0.0311", "123456.789012", "1e-05"]
    values = np.array([float(v) for v in typed[:7]])
    traj = Trajectory(np.array([0.0, 0.1]), np.vstack([values, values]), UR_JOINTS, (0, 1))
    text = csv_text(traj)
    assert text.splitlines()[1] == "0," + ",".join(typed[:7])
    more = Trajectory(np.array([0.0]), np.array([[float(typed[7]), float(typed[8]), 0, 0, 0, 0, 0]]), UR_JOINTS, (0,))
    assert csv_text(more).splitlines()[1].split(",")[1:3] == typed[7:9]


def test_csv_lines_and_terminator():
    traj = _awkward_trajectory(n=5)
    text = csv_text(traj)
    assert text.endswith("\n") and not text.endswith("\n\n")
    assert "\r" not in text
    lines = text.split("\n")[:-1]
    assert len(lines) == 1 + 5
    assert all(line.count(",") == 7 for line in lines)


def test_csv_of_integer_valued_rows_still_parses_as_floats():
    traj = Trajectory(np.array([0.0, 1.0, 2.0]), np.arange(21, dtype=float).reshape(3, 7), UR_JOINTS, (0, 2))
    _, values, _ = _parse(csv_text(traj))
    assert np.array_equal(np.array(values)[:, 1:], traj.joints)
    assert np.array_equal(np.array(values)[:, 0], traj.times)


# -- atomic writing --------------------------------------------------------------------------


def _leftovers(folder: Path, target: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name != target.name)


def _python_text(table: np.ndarray) -> str:
    """The CSV lines of ``table`` as Python's own ``%`` formatting writes NUMBER (the reference)."""
    table = np.asarray(table, dtype=float) + 0.0
    line = ",".join([export.NUMBER] * table.shape[1]) + "\n"
    return (line * len(table)) % tuple(table.ravel().tolist())


def _hard_numbers(rng: np.random.Generator) -> np.ndarray:
    """Numbers where 12-digit %g text is easy to get wrong: every decade the format can meet, powers
    of ten and their neighbours, exact and near ties at the 13th digit, fixed/exponent switches,
    values the vectorised path leaves to Python (tiny, huge, subnormal, not finite), and the signs."""
    decades = 10.0 ** rng.integers(-16, 40, 40_000)
    parts = [
        rng.uniform(-1.0, 1.0, 40_000) * decades,
        rng.uniform(-7.0, 7.0, 40_000),  # joints [rad]
        np.round(rng.uniform(-10.0, 10.0, 20_000), int(rng.integers(0, 12))),  # short decimals
        decades * (1.0 + rng.integers(-6, 7, 40_000) * 2.0**-52),  # at powers of ten
        (rng.integers(10**11, 10**12, 20_000) + 0.5) * 10.0 ** rng.integers(-20, 20, 20_000),  # ties
        (rng.integers(10**11, 10**12, 20_000) + 0.5 + rng.uniform(-1e-3, 1e-3, 20_000))
        * 10.0 ** rng.integers(-20, 20, 20_000),  # near ties
        np.array([0.0, -0.0, 1e-4, 1e-5, 9.99999999999e-5, 9.999999999995e-5, 99999999999.95, 999999999999.5,
                  1e11, 1e12, 1e-11, 1e-12, 9.9999999999995e-12, 1e33, 1e34, 9.99999999999e33, 1000000000005.0,
                  5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, np.nan, np.inf, -np.inf, 0.1 + 0.2]),
    ]
    x = np.concatenate(parts)
    x = np.concatenate([x, -x])
    return x[:len(x) // 8 * 8].reshape(-1, 8)


def test_csv_numbers_are_pythons_own_text_of_the_format():
    # the vectorised formatter writes exactly the characters of NUMBER % value, number by number
    rng = np.random.default_rng(20261216)
    table = _hard_numbers(rng)
    ours, python = export.format_rows(table).split("\n"), _python_text(table).split("\n")
    assert len(ours) == len(python)
    wrong = [(a, b) for a, b in zip(ours, python) if a != b]
    assert not wrong, wrong[:5]
    for shape in ((1, 1), (3, 0), (0, 3), (5, 1)):
        t = rng.uniform(-3, 3, shape)
        assert export.format_rows(t) == _python_text(t)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=1, max_size=64))
def test_any_doubles_are_written_as_pythons_own_text(values):
    # hypothesis's floats lean on the edges (subnormals, powers of two, ties, huge and tiny)
    table = np.array(values, dtype=float)[:, None]
    assert export.format_rows(table) == _python_text(table)


def test_csv_numbers_of_a_plan_are_pythons_own_text(plans):
    traj = plans(PROGRAMS / "paper_ur10_line.yaml").trajectory
    table = np.column_stack([traj.times, traj.joints])
    assert export.format_rows(table) == _python_text(table)


def write_atomic(path, text) -> None:
    """One file staged and committed: what every command's writing does for each output."""
    with Staging() as staging:
        staging.text(path, text)
        staging.commit()


def test_write_atomic_writes_exactly_the_text(tmp_path):
    target = tmp_path / "traj.csv"
    text = csv_text(_awkward_trajectory()) + "ünïcode ✓\n"
    write_atomic(target, text)
    assert target.read_bytes() == text.encode("utf-8")
    assert _leftovers(tmp_path, target) == []
    # replacing an existing file
    write_atomic(target, "t,cart\n0.0,0.5\n")
    assert target.read_text() == "t,cart\n0.0,0.5\n"
    assert _leftovers(tmp_path, target) == []


def test_write_atomic_accepts_a_bare_file_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_atomic(Path("out.csv"), "x\n")
    assert (tmp_path / "out.csv").read_text() == "x\n"
    assert _leftovers(tmp_path, tmp_path / "out.csv") == []


def _failing(exc):
    def fail(*args, **kwargs):
        raise exc
    return fail


@pytest.mark.parametrize("how", ["replace", "fsync", "encode"])
def test_write_atomic_failure_leaves_target_untouched(tmp_path, monkeypatch, how):
    target = tmp_path / "traj.csv"
    target.write_text("original\n")
    before = target.stat()
    text = "new contents\n"
    if how == "replace":
        monkeypatch.setattr(files.os, "replace", _failing(OSError(28, "No space left on device")))
        expected = OSError
    elif how == "fsync":
        monkeypatch.setattr(files.os, "fsync", _failing(OSError(5, "Input/output error")))
        expected = OSError
    else:
        text = "half written \udc80 (a lone surrogate cannot be encoded)\n"
        expected = UnicodeEncodeError
    with pytest.raises(expected):
        write_atomic(target, text)
    assert target.read_text() == "original\n"
    assert target.stat().st_ino == before.st_ino  # the very same file, not a replacement
    assert _leftovers(tmp_path, target) == []  # no temporary file left behind


def test_write_atomic_failure_on_a_new_target_creates_nothing(tmp_path, monkeypatch):
    target = tmp_path / "new.csv"
    monkeypatch.setattr(files.os, "replace", _failing(OSError(13, "Permission denied")))
    with pytest.raises(OSError):
        write_atomic(target, "x\n")
    assert list(tmp_path.iterdir()) == []


def test_write_atomic_missing_folder_raises_oserror(tmp_path):
    with pytest.raises(OSError):
        write_atomic(tmp_path / "no" / "such" / "dir" / "traj.csv", "x\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077, 0o002, 0o000])
def test_write_atomic_permissions_respect_the_umask(tmp_path, mask):
    target = tmp_path / "traj.csv"
    old = os.umask(mask)
    try:
        write_atomic(target, "x\n")
        assert os.umask(mask) == mask  # write_atomic left the process umask as it found it
        # a plain open() under the same umask, for comparison
        plain = tmp_path / "plain.txt"
        with open(plain, "w"):
            pass
    finally:
        os.umask(old)
    mode = stat.S_IMODE(target.stat().st_mode)
    assert mode == 0o666 & ~mask
    assert mode == stat.S_IMODE(plain.stat().st_mode)


def _open_fds() -> set[str]:
    return set(os.listdir("/proc/self/fd"))


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc/self/fd")
def test_write_atomic_failure_before_fdopen_closes_the_descriptor(tmp_path, monkeypatch):
    target = tmp_path / "traj.csv"
    monkeypatch.setattr(files.os, "fchmod", _failing(OSError(1, "Operation not permitted")))
    before = _open_fds()
    for _ in range(3):
        with pytest.raises(OSError):
            write_atomic(target, "x\n")
    assert list(tmp_path.iterdir()) == []  # the temporary file itself is removed
    assert _open_fds() - before == set(), "file descriptors leaked"


# -- the CSV at a rate, with velocities, in SI and in mm/deg ------------------------------------------------------


def parse_csv(text: str) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


MULTI = PROGRAMS / "ur10_multi_segment.yaml"


def test_csv_default_is_the_format(plans):
    traj = plans(MULTI).trajectory
    lines = [",".join(traj.header)]
    for t, q in zip(traj.times.tolist(), traj.joints.tolist()):
        lines.append(",".join(f"{v + 0.0:.12g}" for v in [t, *q]))  # program-format.md: %.12g, no -0
    assert csv_text(traj) == "\n".join(lines) + "\n"
    assert csv_text(traj, velocities=False, units="si") == csv_text(traj)


def test_csv_velocities_and_degrees(resampled):
    r = resampled(MULTI, 500.0, velocities=True)
    traj = r.trajectory
    names = list(traj.joint_names)
    header, si = parse_csv(csv_text(traj, velocities=True))
    assert header == ["t", "cart", *names, "cart_vel", *(f"{n}_vel" for n in names)]
    np.testing.assert_allclose(si[:, 8:], np.gradient(traj.joints, traj.times, axis=0), rtol=0, atol=1e-12)
    assert np.all(r.rate.velocities[0] == 0.0)  # rest at P1 (quintic): exactly, and nearly on the rows
    assert np.abs(si[0, 8:]).max() < 1e-3
    header, exact = parse_csv(csv_text(traj, velocities=r.rate.velocities))
    np.testing.assert_allclose(exact[:, 8:], r.rate.velocities, rtol=NUMBER_RELATIVE_ERROR, atol=0)
    text = csv_text(traj, velocities=r.rate.velocities, units="deg")
    assert ",-0," not in text and ",-0\n" not in text  # -0.0 is written 0
    header, deg = parse_csv(text)
    assert header == ["t", "cart_mm", *(f"{n}_deg" for n in names),
                      "cart_mm_vel", *(f"{n}_deg_vel" for n in names)]
    np.testing.assert_array_equal(deg[:, 0], traj.times)
    np.testing.assert_allclose(deg[:, 1], traj.joints[:, 0] * 1000, rtol=NUMBER_RELATIVE_ERROR, atol=0)
    np.testing.assert_allclose(deg[:, 2:8], np.degrees(traj.joints[:, 1:]), rtol=NUMBER_RELATIVE_ERROR, atol=1e-12)
    np.testing.assert_allclose(deg[:, 8], r.rate.velocities[:, 0] * 1000, rtol=NUMBER_RELATIVE_ERROR, atol=0)
    np.testing.assert_allclose(deg[:, 9:], np.degrees(r.rate.velocities[:, 1:]), rtol=NUMBER_RELATIVE_ERROR,
                               atol=1e-12)
    with pytest.raises(ValueError, match="units"):
        csv_text(traj, units="rad")
    with pytest.raises(ValueError, match="shape"):
        csv_text(traj, velocities=r.rate.velocities[:-1])


@pytest.mark.parametrize("units", ["si", "deg"])
def test_csv_with_velocities_has_both_cart_columns(units):
    result = planned(125.0)
    traj, vel = result.trajectory, result.rate.velocities
    header, table = parse_csv(csv_text(traj, vel, units))
    if units == "si":
        names = ["cart_x", "cart_y", *UR_JOINTS]
        scale = np.ones(8)
    else:
        names = ["cart_x_mm", "cart_y_mm", *(f"{n}_deg" for n in UR_JOINTS)]
        scale = np.r_[1000.0, 1000.0, np.full(6, 180.0 / np.pi)]
    assert header == ["t", *names, *(f"{n}_vel" for n in names)]
    np.testing.assert_array_equal(table[:, 0], traj.times)
    np.testing.assert_allclose(table[:, 1:9], traj.joints * scale, rtol=NUMBER_RELATIVE_ERROR, atol=0)
    np.testing.assert_allclose(table[:, 9:], vel * scale, rtol=NUMBER_RELATIVE_ERROR, atol=0)
    if units == "deg":  # the y axis in mm too: 0.1 m is 100 mm at the start
        assert table[0, 1:3].tolist() == [500.0, 100.0]


@pytest.mark.parametrize("last, chunk_rows", [(1e-6, 20_000), (1e-6, 2), (0.25, 20_000)])
def test_row_times_too_close_for_12_digits_are_written_apart(last, chunk_rows):
    """No time appears twice (the contract): a 1e-6 s interval at t = 1999998 s is below what 12 significant
    digits tell apart, so t gets the digits that write every row apart and round-trip to its own interval;
    the other columns keep 12 digits, and rows that 12 digits tell apart are written as ever."""
    times = np.array([0.0, 999_999.0, 1_999_998.0, 1_999_998.0 + last])
    joints = np.tile(np.array([0.5, 1 / 3, -np.pi, 0.1, 0.2, 0.3, 0.4]), (4, 1))
    traj = Trajectory(times, joints, UR_JOINTS, (0, 1, 2, 3))
    text = "".join(export.csv_chunks(traj, chunk_rows=chunk_rows))
    rows = _parse(text)[2]
    written = [row[0] for row in rows]
    assert len(set(written)) == len(written) == 4
    read = np.array([float(t) for t in written])
    np.testing.assert_allclose(np.diff(read), np.diff(times), rtol=1e-6, atol=0)
    assert all(row[1:] == [export.NUMBER % v for v in joints[0]] for row in rows)
    if last == 0.25:  # 12 digits tell these apart: the text is the usual one
        assert written == [export.NUMBER % t for t in times]
    else:
        assert export.NUMBER % times[2] == export.NUMBER % times[3]  # what the 12 digits would have written


def test_the_cart_csv_beside_a_script_writes_close_times_apart_too():
    """The cart CSV a URScript export writes (t + delay, the cart) takes the trajectory CSV's time digits."""
    from cobotplan.outputs.urscript import cart_csv_text

    times = np.array([0.0, 999_999.0, 1_999_998.0, 1_999_998.0 + 1e-6])
    traj = Trajectory(times, np.tile(np.array([0.5, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), (4, 1)), UR_JOINTS, (0, 1, 2, 3))
    lines = cart_csv_text(traj, 0.1).splitlines()
    assert lines[0] == "t,cart"
    written = [line.split(",")[0] for line in lines[1:]]
    assert len(set(written)) == 4
    np.testing.assert_allclose(np.diff([float(t) for t in written]), np.diff(times), rtol=1e-6, atol=0)
