"""Outputs all or nothing (cobotplan.outputs.files): what cannot be written is refused before any
work, with the path and why; a command's files land together or not at all; and the paths of a
command's outputs never meet each other or the program being read."""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.errors import InputError
from cobotplan.outputs import files
from cobotplan.outputs.files import Staging, Target, check_targets

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
PAPER = PROGRAMS / "paper_ur10_line.yaml"


def invoke(args: list[str]):
    return CliRunner().invoke(app, args)


def _everything(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture
def paper(tmp_path) -> Path:
    copy = tmp_path / "paper.yaml"
    shutil.copy(PAPER, copy)
    return copy


# -- refused before any work ------------------------------------------------------------------------------------


@pytest.mark.parametrize("first, second", [("--urscript", "--cart-csv"), ("--ros2", "--rosbag")])
def test_two_outputs_on_one_path_are_refused_before_planning(tmp_path, paper, first, second):
    same = tmp_path / "same.x"
    result = invoke(["export", str(paper), first, str(same), second, str(same), "--rate", "125"])
    assert result.exit_code == 2, result.output
    assert result.output == (f"error: {same}: cannot write the output: {first} writes it too (give each output "
                             "its own path) (choose another output path)\n")
    assert _everything(tmp_path) == ["paper.yaml"]


def test_a_file_inside_the_bag_folder_is_refused(tmp_path, paper):
    bag = tmp_path / "bag"
    goal = bag / "goal.yaml"
    with pytest.raises(InputError) as err:
        check_targets([Target("--rosbag", bag, "new folder"), Target("--ros2", goal)])
    assert str(err.value).endswith("cannot write the output: folder "
                                   f"'{bag}' does not exist (choose another output path)")
    bag.mkdir()
    with pytest.raises(InputError) as err:
        check_targets([Target("--ros2", goal), Target("--rosbag", tmp_path / "bag2", "new folder"),
                       Target("-o", tmp_path / "bag2" / "x.csv")])
    assert "cannot write the output: folder" in str(err.value)  # bag2 is not there yet
    with pytest.raises(InputError) as err:
        check_targets([Target("-o", tmp_path / "x.csv"), Target("--rosbag", tmp_path, "new folder")])
    assert "exists (give a new folder)" in str(err.value)


@pytest.mark.parametrize("spelling", ["same", "dotted", "symlink"])
def test_an_output_on_the_program_being_read_is_refused(tmp_path, paper, spelling):
    before = paper.read_bytes()
    target = {"same": paper, "dotted": tmp_path / "sub" / ".." / paper.name,
              "symlink": tmp_path / "link.yaml"}[spelling]
    (tmp_path / "sub").mkdir()
    if spelling == "symlink":
        target.symlink_to(paper)
    result = invoke(["plan", str(paper), "-o", str(target)])
    assert result.exit_code == 2, result.output
    assert result.output == (f"error: {target}: cannot write the output: it is the program being read, which -o "
                             "would replace (choose another output path)\n")
    assert paper.read_bytes() == before
    result = invoke(["report", str(paper), "-o", str(target)])
    assert result.exit_code == 2 and "it is the program being read" in result.output
    assert paper.read_bytes() == before


def test_plot_into_a_file_or_an_unwritable_folder_is_refused_by_plan_and_compare(tmp_path, paper, monkeypatch):
    afile = tmp_path / "afile"
    afile.write_text("keep\n")
    for command in ("plan", "compare"):
        result = invoke([command, str(paper), "--plot", str(afile)])
        assert result.exit_code == 2, result.output
        assert result.output == (f"error: {afile}: cannot write the output: '{afile}' exists and is not a folder "
                                 "(give a folder for the figures) (choose another output path)\n")
    assert afile.read_text() == "keep\n"
    rodir = tmp_path / "rodir"
    rodir.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: False if Path(p) == rodir else real(p, mode, **k))
    for command in ("plan", "compare"):
        result = invoke([command, str(paper), "--plot", str(rodir / "new" / "figs")])
        assert result.exit_code == 2, result.output
        assert result.output == (f"error: {rodir / 'new' / 'figs'}: cannot write the output: folder '{rodir}' is "
                                 "not writable (choose another output path)\n")
    assert _everything(rodir) == []


def test_a_name_too_long_for_the_file_system_is_refused_in_every_writing_command(tmp_path, paper):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    long = tmp_path / ("a" * (limit + 1) + ".csv")
    for args in (["plan", str(paper), "-o", str(long)], ["report", str(paper), "-o", str(long)],
                 ["export", str(paper), "--urscript", str(long)], ["export", str(paper), "--rosbag", str(long)]):
        result = invoke(args)
        assert result.exit_code == 2, (args, result.output)
        assert result.output == (f"error: {long}: cannot write the output: its name is longer than the {limit} "
                                 "bytes a name may have here (choose another output path)\n"), args
    result = invoke(["plan", str(paper), "--plot", str(tmp_path / ("b" * (limit + 1)) / "figs")])
    assert result.exit_code == 2 and f"longer than the {limit} bytes a name may have here" in result.output
    assert _everything(tmp_path) == ["paper.yaml"]


def test_a_name_at_the_limit_is_written_its_temporary_file_fitting_too(tmp_path, paper):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    longest = tmp_path / ("a" * (limit - 4) + ".csv")
    result = invoke(["plan", str(paper), "-q", "-o", str(longest)])
    assert result.exit_code == 0, result.output
    assert longest.read_text().startswith("t,cart,")


def test_a_long_program_name_gives_figures_names_the_file_system_takes(tmp_path, paper):
    text = paper.read_text()
    assert "name: paper-ur10-line" in text
    paper.write_text(text.replace("name: paper-ur10-line", "name: " + "x" * 400))
    result = invoke(["plan", str(paper), "-q", "--plot", str(tmp_path / "figs")])
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["x" * files_plots_name_chars() + "-corridor-cart-law.png",
                     "x" * files_plots_name_chars() + "-corridor-joints.png"]


def files_plots_name_chars() -> int:
    from cobotplan.outputs.plots import NAME_CHARS

    return NAME_CHARS


def test_standard_output_is_refused_where_only_plan_writes_it(tmp_path, paper, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for args in (["report", str(paper), "-o", "-"], ["export", str(paper), "--urscript", "-"],
                 ["export", str(paper), "--ros2", "-"], ["export", str(paper), "--rosbag", "-"]):
        result = invoke(args)
        assert result.exit_code == 2, (args, result.output)
        assert result.output == ("error: -: cannot write the output: only plan -o writes to standard output ('-'); "
                                 "give a file (its absolute path for one named '-') (choose another output "
                                 "path)\n"), args
    assert _everything(tmp_path) == ["paper.yaml"]


def test_an_output_no_file_can_be_made_in_is_found_before_planning_and_no_figure_is_left(tmp_path, paper):
    out = Path("/proc/cobotplan-test-out.csv")  # /proc is writable for os.access as root, but takes no file
    figures = tmp_path / "plk"
    result = invoke(["plan", str(paper), "-o", str(out), "--plot", str(figures)])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(f"error: {out}: cannot write the output: no file can be made in folder '/proc': ")
    assert "corridor" not in result.output  # refused before the plan (its table names the method)
    assert not figures.exists() and not out.exists()


# -- all or nothing ----------------------------------------------------------------------------------------------


def test_a_csv_that_fails_after_the_figures_are_made_leaves_neither(tmp_path, paper, monkeypatch):
    figures = tmp_path / "new" / "figs"
    out = tmp_path / "paper.csv"
    out.write_text("previous\n")
    real = files.tempfile.mkstemp

    def full(*args, prefix="", **kwargs):
        if prefix.startswith(f".{out.name}."):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, prefix=prefix, **kwargs)

    monkeypatch.setattr(files.tempfile, "mkstemp", full)
    result = invoke(["plan", str(paper), "-o", str(out), "--plot", str(figures)])
    assert result.exit_code == 2, result.output
    assert result.output.endswith(f"error: {out}: cannot write the output: No space left on device "
                                  "(choose another output path)\n")
    assert "wrote" not in result.output
    assert _everything(tmp_path) == ["paper.csv", "paper.yaml"] and out.read_text() == "previous\n"


def test_an_export_whose_bag_fails_leaves_no_goal_and_no_script(tmp_path, paper, monkeypatch):
    from cobotplan.outputs import ros2

    def broken(*_a, **_k):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(ros2, "_message", broken)
    outputs = ["--urscript", str(tmp_path / "p.script"), "--ros2", str(tmp_path / "g.yaml"),
               "--rosbag", str(tmp_path / "bag")]
    result = invoke(["export", str(paper), *outputs, "--rate", "125"])
    assert result.exit_code == 2, result.output
    assert result.output.endswith(f"error: {tmp_path / 'bag'}: cannot write the output: Input/output error "
                                  "(choose another output path)\n")
    assert _everything(tmp_path) == ["paper.yaml"]


def test_staging_commits_every_file_together_and_discards_them_all_otherwise(tmp_path):
    a, b, bag = tmp_path / "a.txt", tmp_path / "deep" / "er" / "b.png", tmp_path / "bag"
    a.write_text("old\n")
    with Staging() as staging:
        staging.text(a, iter(["new", "\n"]), total=2)
        staging.folder(b.parent)
        staging.binary(b, lambda handle: handle.write(b"\x89PNG"))
        staging.tree(bag, lambda folder: (folder.mkdir(), (folder / "m.db3").write_bytes(b"db")))
        assert a.read_text() == "old\n" and not b.exists() and not bag.exists()  # nothing before the commit
    assert _everything(tmp_path) == ["a.txt"] and a.read_text() == "old\n"  # discarded, the folders made too
    with Staging() as staging:
        staging.text(a, "new\n")
        staging.folder(b.parent)
        staging.binary(b, lambda handle: handle.write(b"\x89PNG"))
        staging.tree(bag, lambda folder: (folder.mkdir(), (folder / "m.db3").write_bytes(b"db")))
        assert staging.commit() == [a, b, bag]
    assert _everything(tmp_path) == ["a.txt", "bag", "bag/m.db3", "deep", "deep/er", "deep/er/b.png"]
    assert a.read_text() == "new\n" and b.read_bytes() == b"\x89PNG" and (bag / "m.db3").read_bytes() == b"db"
    mask = os.umask(0o022)
    os.umask(mask)
    assert all((p.stat().st_mode & 0o777) == 0o666 & ~mask for p in (a, b))


def test_a_discarded_staging_keeps_a_folder_that_something_else_wrote_into(tmp_path):
    made = tmp_path / "made"
    with Staging() as staging:
        staging.folder(made / "inner")
        (made / "theirs.txt").write_text("keep\n")
    assert _everything(tmp_path) == ["made", "made/theirs.txt"]


def test_temporary_names_keep_a_prefix_of_the_target_name(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    target = tmp_path / ("n" * limit)
    with Staging() as staging:
        staging.text(target, "x\n")
        (tmp,) = [p for p in tmp_path.iterdir()]
        assert tmp.name.startswith("." + "n" * files.TEMPORARY_NAME + ".") and tmp.name.endswith(".tmp")
        staging.commit()
    assert target.read_text() == "x\n"


def test_a_commit_that_fails_half_way_puts_back_what_it_had_replaced(tmp_path, monkeypatch):
    a, b, bag = tmp_path / "a.txt", tmp_path / "b.txt", tmp_path / "bag"
    a.write_text("old a\n")
    real = os.replace

    def refuse_b(src, dst):
        if Path(dst) == b:
            raise OSError(errno.EIO, "Input/output error")
        return real(src, dst)

    monkeypatch.setattr(files.os, "replace", refuse_b)
    with Staging() as staging:
        staging.text(a, "new a\n")
        staging.tree(bag, lambda folder: (folder.mkdir(), (folder / "m.db3").write_bytes(b"db")))
        staging.text(b, "new b\n")
        with pytest.raises(OSError, match="Input/output error"):
            staging.commit()
        assert staging.writing == b
    assert _everything(tmp_path) == ["a.txt"] and a.read_text() == "old a\n"


def test_a_dangling_symlink_where_a_bag_goes_is_refused_before_planning(tmp_path, paper):
    bag = tmp_path / "bag"
    bag.symlink_to(tmp_path / "nowhere")
    result = invoke(["export", str(paper), "--ros2", str(tmp_path / "g.yaml"), "--rosbag", str(bag)])
    assert result.exit_code == 2, result.output
    assert result.output == (f"error: {bag}: cannot write the output: '{bag}' exists (give a new folder) (choose "
                             "another output path)\n")
    assert _everything(tmp_path) == ["bag", "paper.yaml"]


def test_temporary_names_are_cut_by_bytes_for_names_of_wide_characters(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    target = tmp_path / ("\U0001F916" * (limit // 4 - 1))  # 4 bytes a character: just under the limit
    assert len(os.fsencode(target.name)) <= limit
    check_targets([Target("-o", target)])
    with Staging() as staging:
        staging.text(target, "x\n")
        staging.commit()
    assert target.read_text() == "x\n"


@pytest.mark.parametrize("name", [".", "/"])
def test_a_script_path_that_names_a_folder_is_refused_as_any_output(tmp_path, paper, name):
    result = invoke(["export", str(paper), "--urscript", name])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit), result.output
    assert result.output == f"error: {name}: cannot write the output: it is a directory (choose another output path)\n"
