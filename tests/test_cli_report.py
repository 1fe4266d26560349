"""``cobotplan report`` on the command line: a plan that fails with the chosen method exits 1 with the report
written, bad input and usage errors exit 2 and write nothing, the write is atomic, and the other commands do not
import the report's libraries."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import PROGRAMS
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.plan import plan_program
from cobotplan.program import load_program

runner = CliRunner()


def _escape(text: str) -> str:
    import html

    return html.escape(text)


def test_a_plan_that_fails_with_the_chosen_method_exits_1_with_the_report_written(tmp_path):
    out = tmp_path / "linear.html"
    result = runner.invoke(app, ["report", str(PROGRAMS / "paper_ur10_line.yaml"), "-o", str(out), "-m", "linear"])
    assert result.exit_code == 1, result.output
    text = out.read_text()
    plan = plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml"), "linear")
    assert not plan.ok
    assert f"linear failed: {plan.segments[0].reason}" in text
    for finding in plan.findings:
        assert _escape(finding.message) in text
        assert f"{plan.label(finding)}: {finding.message}" in result.output.replace("\n", " ")


def test_bad_input_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((PROGRAMS / "paper_ur10_line.yaml").read_text().replace("radius: 0.2", "radius: -0.2"))
    out = tmp_path / "r.html"
    out.write_text("previous")
    result = runner.invoke(app, ["report", str(bad), "-o", str(out)])
    assert result.exit_code == 2 and "error:" in result.output and "radius" in result.output
    assert out.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "r.html"]


@pytest.mark.parametrize("args, message", [
    (["-o", "{tmp}/missing/r.html"], "folder '{tmp}/missing' does not exist"),
    (["-o", "{tmp}"], "it is a directory"),
    (["-o", "{tmp}/r.html", "--method", "teleport"],
     "'teleport' is not one of 'corridor', 'variational', 'linear', 'redundant'"),
])
def test_usage_errors_exit_2(tmp_path, args, message):
    args = [a.format(tmp=tmp_path) for a in args]
    result = runner.invoke(app, ["report", str(PROGRAMS / "paper_ur10_line.yaml"), *args])
    assert result.exit_code == 2 and message.format(tmp=tmp_path) in result.output
    assert list(tmp_path.iterdir()) == []


def test_the_write_is_atomic(tmp_path, monkeypatch):
    import cobotplan.outputs.files as files_module

    out = tmp_path / "r.html"
    out.write_text("previous")
    real = files_module.os.replace

    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files_module.os, "replace", refuse)
    result = runner.invoke(app, ["report", str(PROGRAMS / "ur3_line.yaml"), "-o", str(out)])
    monkeypatch.setattr(files_module.os, "replace", real)
    assert result.exit_code == 2 and "No space left on device" in result.output
    assert out.read_text() == "previous" and [p.name for p in tmp_path.iterdir()] == ["r.html"]


def test_other_commands_do_not_import_the_report_s_libraries():
    code = ("import sys, cobotplan.cli, cobotplan.plan, cobotplan.check; "
            "print(sorted(m for m in ('meshcat', 'matplotlib', 'umsgpack') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
