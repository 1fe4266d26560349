"""The README's examples, run again: every command it shows with its output, and the facts it quotes.

The convention (README.md): a fenced ```` ```console ```` block holds commands, each on a line
that starts with ``$ `` (a trailing backslash continues it on the next line), and after each
command the output the README shows for it. Every console block is an example and runs here:

- in a fresh folder per block, in which ``programs`` and ``tests`` are the repository's, so
  that paths read as from the repository's root and the files a block writes stay in the
  folder;
- ``cobotplan ...`` through typer's CliRunner on :data:`cobotplan.cli.app`, its stdout and
  stderr interleaved as a terminal shows them (``NO_COLOR`` set; the tables are 160 columns
  wide, as on any stream that is not a terminal);
- ``echo $?`` prints the exit code of the command before it; a ``cobotplan`` command that is
  not followed by ``echo $?`` must exit 0;
- ``head -N FILE``, ``tail -N`` and ``cut -c1-M``, joined by ``|``, read the files the block wrote;
  any other command is a defect of the README (it shows output nothing checks).

The shown output and the real one are compared line by line after normalising only what
varies from run to run: trailing spaces, and the wall-time columns of the tables (``solve s``
of plan, ``time s`` of compare). A shown line that starts with ``...`` stands for any number of
lines (the README's way of leaving a repeated table out); every other line must match exactly.
"""

from __future__ import annotations

import difflib
import json
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.findings import Reason
from cobotplan.program import load_program

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
#: Folders of the repository that the examples' paths name.
LINKED = ("programs", "tests")
#: Table columns that hold wall times [s]: their cells are not compared.
TIME_COLUMNS = ("solve s", "time s")
PIPE_COMMANDS = ("head", "tail", "cut")
#: How the README's two-axis figure is made (tools/cart_law_figure.py's own docstring says the same).
FIGURE_COMMAND = "python tools/cart_law_figure.py tests/data/two_axes/overtake_near.yaml -o docs/two-axes-overtake.png"

runner = CliRunner()


# -- reading the README ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Step:
    """One ``$`` command of a console block and the output shown after it."""

    command: str
    expected: tuple[str, ...]
    line: int  # 1-based line of the README where the command starts


@dataclass(frozen=True)
class Example:
    """One ```console block: its steps, in order."""

    line: int
    steps: tuple[Step, ...]

    @property
    def name(self) -> str:
        words = self.steps[0].command.split()[:3] if self.steps else ["empty"]
        return f"L{self.line}-{'-'.join(Path(w).stem for w in words)}"


def fenced_blocks(text: str, language: str) -> list[tuple[int, list[str]]]:
    """(first line of the content, its lines) of every ```language fenced block of ``text``."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        if lines[i].strip() == f"```{language}":
            start, i = i + 1, i + 1
            while i < len(lines) and lines[i].strip() != "```":
                i += 1
            blocks.append((start + 1, lines[start:i]))
        i += 1
    return blocks


def parse_console(first_line: int, lines: list[str]) -> Example:
    """The steps of one console block (its content ``lines``, starting at README line ``first_line``)."""
    steps: list[Step] = []
    command, start, expected = None, 0, []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            if command is not None:
                steps.append(Step(command, tuple(expected), start))
            start, parts = first_line + i, [line[2:]]
            while parts[-1].endswith("\\") and i + 1 < len(lines):
                parts[-1] = parts[-1][:-1]
                i += 1
                parts.append(lines[i].strip())
            command, expected = " ".join(p.strip() for p in parts), []
        elif command is None:
            raise AssertionError(f"README.md:{first_line + i}: a console block must start with a '$ ' command")
        else:
            expected.append(line)
        i += 1
    if command is not None:
        steps.append(Step(command, tuple(expected), start))
    return Example(first_line - 1, tuple(steps))


def examples() -> list[Example]:
    return [parse_console(start, lines) for start, lines in fenced_blocks(README.read_text(), "console")]


def section(text: str, heading: str) -> str:
    """The body of the ``## heading`` section of ``text`` (up to the next ``## ``)."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert match, f"README.md has no '## {heading}' section"
    return match.group(1)


# -- running a step --------------------------------------------------------------------------------


@dataclass
class Shell:
    """The state of one block's run: its folder and the last exit code."""

    folder: Path
    last_code: int = 0

    def run(self, step: Step, exit_shown: bool) -> str:
        words = shlex.split(step.command)
        if words[0] == "cobotplan":
            result = runner.invoke(app, words[1:], env={"NO_COLOR": "1"})
            if result.exception is not None and not isinstance(result.exception, SystemExit):
                raise AssertionError(f"README.md:{step.line}: '{step.command}' raised") from result.exception
            self.last_code = result.exit_code
            if not exit_shown:
                assert result.exit_code == 0, (f"README.md:{step.line}: '{step.command}' exited "
                                               f"{result.exit_code}; show it with '$ echo $?' or fix the example:\n"
                                               f"{result.output}")
            return result.output
        if words == ["echo", "$?"]:
            return f"{self.last_code}\n"
        return self.pipeline(step, words)

    def pipeline(self, step: Step, words: list[str]) -> str:
        """``head``/``tail``/``cut`` stages joined by ``|``, the first reading a file of the block."""
        stages, current = [], []
        for word in words:
            if word == "|":
                stages.append(current)
                current = []
            else:
                current.append(word)
        stages.append(current)
        lines: list[str] | None = None
        for k, stage in enumerate(stages):
            name, args = stage[0], stage[1:]
            assert name in PIPE_COMMANDS, (f"README.md:{step.line}: '{step.command}': only cobotplan, echo $? and "
                                           f"{', '.join(PIPE_COMMANDS)} are run; an output nothing runs is unchecked")
            if k == 0:
                assert len(args) == 2 and name in ("head", "tail"), f"README.md:{step.line}: give head/tail -N FILE"
                lines = (self.folder / args[1]).read_text().splitlines()
                args = args[:1]
            assert lines is not None and len(args) == 1, f"README.md:{step.line}: unsupported '{' '.join(stage)}'"
            if name == "cut":
                match = re.fullmatch(r"-c1-(\d+)", args[0])
                assert match, f"README.md:{step.line}: cut takes -c1-M here"
                lines = [line[:int(match.group(1))] for line in lines]
            else:
                count = int(args[0].lstrip("-"))
                lines = lines[:count] if name == "head" else lines[-count:]
        assert lines is not None
        return "".join(line + "\n" for line in lines)


# -- comparing -------------------------------------------------------------------------------------


def _cells(line: str, bar: str) -> list[str]:
    return line.split(bar)


def normalise(text: str) -> list[str]:
    """Lines without trailing spaces, the wall-time cells of every table blanked, file sizes to one
    decimal in MB (the report's PNGs vary by a few kB with the encoder), no trailing blank lines."""
    lines = [re.sub(r"\((\d+\.\d)\d MB\)", r"(\1 MB)", line.rstrip()) for line in text.splitlines()]
    out: list[str] = []
    header: list[str] | None = None
    times: set[int] = set()
    for line in lines:
        if line.startswith("┏"):
            header, times = None, set()
        elif line.startswith("┃"):
            cells = _cells(line, "┃")
            header = cells if header is None else [f"{a.strip()} {b.strip()}" for a, b in zip(header, cells)]
            times = {i for i, cell in enumerate(header) if cell.strip().endswith(TIME_COLUMNS)}
        elif line.startswith("│") and times:
            cells = _cells(line, "│")
            line = "│".join("<wall time>" if i in times and cell.strip() else cell for i, cell in enumerate(cells))
        out.append(line)
    while out and not out[-1]:
        out.pop()
    return out


def mismatch(expected: tuple[str, ...] | list[str], actual: str) -> str | None:
    """None when ``actual`` is what ``expected`` shows (``...`` lines match any lines), else a diff."""
    want, got = normalise("\n".join(expected)), normalise(actual)
    pattern = "".join(r"(?:[^\n]*\n)*?" if line.lstrip().startswith("...") else re.escape(line) + r"\n"
                      for line in want)
    if re.fullmatch(pattern, "".join(line + "\n" for line in got)):
        return None
    return "\n".join(difflib.unified_diff(want, got, "README", "actual", lineterm=""))


# -- the tests -------------------------------------------------------------------------------------

EXAMPLES = examples()


def test_the_readme_has_examples_with_outputs():
    """Every shown command is in a console block (so it runs here), and every console block shows one."""
    assert len(EXAMPLES) >= 10
    text = README.read_text()
    outside = re.sub(r"^```console\n.*?^```$", "", text, flags=re.M | re.S)
    stray = [line for line in outside.splitlines() if line.lstrip().startswith("$ ")]
    assert not stray, f"commands shown outside a ```console block, so never checked: {stray}"
    for example in EXAMPLES:
        assert example.steps, f"README.md:{example.line}: an empty console block"
        for step in example.steps:
            assert step.expected or step.command.startswith("cobotplan"), \
                f"README.md:{step.line}: '{step.command}' shows no output"


@pytest.mark.parametrize("example", EXAMPLES, ids=[e.name for e in EXAMPLES])
def test_readme_example(example: Example, tmp_path, monkeypatch):
    for name in LINKED:
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    shell = Shell(tmp_path)
    steps = example.steps
    for k, step in enumerate(steps):
        exit_shown = k + 1 < len(steps) and steps[k + 1].command == "echo $?"
        diff = mismatch(step.expected, shell.run(step, exit_shown))
        assert diff is None, f"README.md:{step.line}: '{step.command}' prints otherwise:\n{diff}"


def test_the_comparison_can_fail():
    """The normalisation forgives the wall time and trailing spaces, and nothing else."""
    shown = [
        "┏━━━━━┳━━━━━━━━━┳━━━━━━━━━┓",
        "┃ seg ┃ min m   ┃ solve s ┃",
        "┡━━━━━╇━━━━━━━━━╇━━━━━━━━━┩",
        "│   1 │ 0.21003 │   0.141 │",
        "└─────┴─────────┴─────────┘",
        "...   (more)",
        "wrote 1001 rows to ur10e.csv",
    ]
    real = "\n".join(shown[:5]).replace("0.141", "2.718") + "   \nnote: one more line\nwrote 1001 rows to ur10e.csv\n"
    assert mismatch(shown, real) is None
    assert mismatch(shown, real.replace("0.21003", "0.21004")) is not None
    assert mismatch(shown, real.replace("1001 rows", "1002 rows")) is not None
    assert mismatch(shown, real + "an extra line\n") is not None
    assert mismatch(shown[:-1] + ["wrote 1001 rows to other.csv"], real) is not None
    assert mismatch(["wrote r.html (2.32 MB)"], "wrote r.html (2.31 MB)\n") is None
    assert mismatch(["wrote r.html (2.32 MB)"], "wrote r.html (2.41 MB)\n") is not None


def test_setup_has_the_two_commands():
    """Set-up: one command installs and runs the main job (an example checked above), one runs the suite."""
    commands = re.findall(r"^    (\S.*)$", section(README.read_text(), "Set-up"), re.M)
    assert len(commands) == 2, commands
    install, job = commands[0].split(" && ")
    assert install == "python3 -m pip install -e ."
    assert job in {s.command for e in EXAMPLES for s in e.steps}
    assert commands[1] == "python3 -m pip install -e '.[test]' && python3 -m pytest"
    ci = (ROOT / ".ci" / "run").read_text().splitlines()  # CI: that install, lint, then exactly that test run
    assert ci.index("python3 -m pip install -e '.[test]'") < ci.index("python3 -m ruff check .") \
        < ci.index("python3 -m mypy cobotplan") < ci.index("python3 -m pytest")


def yaml_programs() -> list[tuple[int, str]]:
    return [(start, "\n".join(lines) + "\n") for start, lines in fenced_blocks(README.read_text(), "yaml")
            if any(line.startswith("version: 1") for line in lines)]


@pytest.mark.parametrize("start, text", yaml_programs(), ids=[f"L{start}" for start, _ in yaml_programs()])
def test_readme_programs_load(start, text, tmp_path):
    path = tmp_path / "readme.yaml"
    path.write_text(text)
    program = load_program(path)
    assert len(program.waypoints) >= 2, f"README.md:{start}"


def test_the_walk_through_program_is_the_one_in_programs():
    walk = [text for _, text in yaml_programs() if "name: ur10e-tool-mm-deg" in text]
    assert walk == [(ROOT / "programs" / "ur10e_tool_mm_deg.yaml").read_text()]


def test_the_planar_program_is_the_one_in_programs(tmp_path):
    """The two-axis declaration is planar_ur10_round_the_flange.yaml, as the README says."""
    (text,) = [text for _, text in yaml_programs() if "axes: [x, y]" in text]
    path = tmp_path / "planar.yaml"
    path.write_text(text)
    shown, real = load_program(path), load_program(ROOT / "programs" / "planar_ur10_round_the_flange.yaml")
    for key in ("axes", "travel", "velocity_limits", "acceleration_limits"):
        assert getattr(shown.cart, key) == getattr(real.cart, key), key
    assert shown.singularity == real.singularity and shown.planner == real.planner
    def taught(program):  # timing: the format's default is quintic
        return [(w.name, w.joints, w.move, w.duration, w.timing or "quintic") for w in program.waypoints]

    assert taught(shown) == taught(real)


def test_via_point_c_checks_as_the_walk_through_says(tmp_path):
    """The waypoint line that ``ik`` prints, pasted with ``move: line, duration: 10``: B -> C passes
    with the max r_C the README quotes."""
    text = README.read_text()
    (line,) = re.findall(r"^(- \{name: C, joints: \[.*\]\})$", text, re.M)
    assert "`- {name: C, joints: [...], move: line, duration: 10}`" in text
    quoted = re.search(r"lists segment B -> C as well \(feasible, max r_C ([0-9.]+) m\)", text)
    assert quoted, "the walk-through quotes B -> C's max r_C"
    program = (ROOT / "programs" / "ur10e_tool_mm_deg.yaml").read_text()
    path = tmp_path / "with_c.yaml"
    path.write_text(program + "  " + line[:-1] + ", move: line, duration: 10}\n")
    result = runner.invoke(app, ["check", str(path), "--json"])
    assert result.exit_code == 0, result.output
    segments = json.loads(result.stdout)["programs"][0]["segments"]
    assert [(s["from"], s["to"], s["feasible"]) for s in segments] == [("A", "B", True), ("B", "C", True)]
    assert f"{segments[1]['max_radius']:.4f}" == quoted.group(1)


def test_the_reasons_are_listed_in_their_precedence():
    """README's table of reasons and man cobotplan-check's list follow cobotplan.findings.Reason."""
    precedence = [reason.value for reason in Reason]
    body = section(README.read_text(), "The three singularities and the reach")
    assert re.findall(r"^\| `([a-z-]+)` \|", body, re.M) == precedence
    man = (ROOT / "man" / "cobotplan-check.1").read_text()
    listed = man.split(".SS Reasons, in order of precedence", 1)[1].split(".PP", 1)[0]
    names = re.findall(r"^\.BR? (.+)$", listed, re.M)
    flat = [word for entry in names for word in re.findall(r"[a-z]+(?:\\?-[a-z]+)*", entry)]
    assert [w.replace("\\-", "-") for w in flat] == precedence


def test_the_dependencies_are_those_of_pyproject():
    """Every runtime dependency is in the README's table with its declared range."""
    project = (ROOT / "pyproject.toml").read_text()
    declared = re.findall(r'^  "([a-z0-9-]+)(>=[^,"]+),(<[^"]+)",', project, re.M)
    body = section(README.read_text(), "Dependencies")
    assert len(declared) >= 11
    for name, low, high in declared:
        row = re.search(rf"^\| {re.escape(name)}( \([a-z]+\))? \| (.*?) \|", body, re.M)
        assert row, f"{name} is not in the README's Dependencies"
        assert row.group(2) == f"≥ {low[2:]}, < {high[1:]}", (name, row.group(2))


def test_the_figure_the_readme_links_exists():
    text = README.read_text()
    for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (ROOT / target).is_file(), target
    assert FIGURE_COMMAND in text


def test_yaml_of_the_in_short_block_is_the_paper_case():
    """The 'In short' program is the paper's case with a rounded step: same robot, rail, radius, joints."""
    (text,) = [text for _, text in yaml_programs() if "robot: {model: ur10}" in text and "P1" in text]
    shown = yaml.safe_load(text)
    paper = yaml.safe_load((ROOT / "programs" / "paper_ur10_line.yaml").read_text())
    assert shown["cart"] == paper["cart"] and shown["singularity"] == paper["singularity"]
    assert [w["joints"] for w in shown["waypoints"]] == [w["joints"] for w in paper["waypoints"]]
    assert shown["planner"]["step"] == pytest.approx(paper["planner"]["step"], abs=1e-9)
