"""Property: whatever a valid program is mutated into, only documented outcomes occur.

Mutations of ``tests/data/bad/base_valid.yaml`` (a small UR10 program that
plans): drop, duplicate, rename and retype keys, perturb numbers, swap choices,
then truncate the text, duplicate or delete lines, or insert random bytes.
For every mutant, through both ``plan -o OUT`` and ``check``:

- the exit code is 0, 1 or 2 (never 3, never an exception out of the app);
- no traceback in the output; exit 2 comes with located ``error: FILE...`` lines;
- ``plan`` writes OUT exactly when it exits 0, and leaves no temporary file;
- ``plan`` and ``check`` agree on whether the input is invalid (exit 2).

``program.MAX_ROWS`` is lowered while fuzzing so that perturbed durations and
steps cannot make a valid program slow to plan; the row budget is then just
one more documented input error.
"""

from __future__ import annotations

import copy
import math
import tempfile
from pathlib import Path
from unittest import mock

import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from cobotplan.cli import app
from cobotplan.program import schema

BASE_PATH = Path(__file__).resolve().parent / "data" / "bad" / "base_valid.yaml"
BASE_TEXT = BASE_PATH.read_text(encoding="utf-8")
BASE = yaml.safe_load(BASE_TEXT)
FUZZ_MAX_ROWS = 3000

runner = CliRunner()


def _paths(node, prefix=()):
    """Every path (tuple of keys and indices) into ``node``, parents before children."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _get(node, path):
    for p in path:
        node = node[p]
    return node


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -0.0, 1e-300, 5e-324, 1e-7, 1e-6, 0.02, 1e6, 1e7, 1e300, -1, 2, 3.5, math.pi]),
)
# Generated text includes '[' and ']' (rich markup-like names must be printed verbatim).
TEXT = st.text(max_size=12)
VALUES = st.one_of(
    st.none(), st.booleans(), NUMBERS, TEXT,
    st.sampled_from(["yes", "off", "0x10", "1_000", "1:30", ".nan", "*a", "&a", "!!python/name:os.system",
                     "ur10", "ur99", "tool0", "line", "arc", "quintic", "variational", "linear", "redundant"]),
    st.lists(NUMBERS, max_size=8), st.dictionaries(TEXT, NUMBERS, max_size=3),
)
CHOICES = {
    ("planner", "method"): ["linear", "variational", "corridor", "redundant", "fast"],
    ("waypoints", 1, "move"): ["line", "arc", "circle"],
    ("waypoints", 1, "timing"): ["linear", "quintic", "trapezoidal", "cubic"],
    ("robot", "model"): ["ur3", "ur5", "ur10", "ur99"],
}


@st.composite
def mutated_data(draw):
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, last = _get(data, path[:-1]), path[-1]
        kind = draw(st.sampled_from(["drop", "retype", "perturb", "rename", "duplicate", "choice"]))
        if kind == "drop":
            del parent[last]
        elif kind == "retype":
            parent[last] = draw(VALUES)
        elif kind == "perturb":
            numbers = [p for p in paths if isinstance(_get(data, p), (int, float))
                       and not isinstance(_get(data, p), bool)]
            if numbers:
                target = draw(st.sampled_from(numbers))
                value = _get(data, target)
                factor = draw(st.sampled_from([-1.0, 0.0, 0.5, 0.999, 1.001, 2.0, 10.0, 1e3, 1e6, 1e300]))
                offset = draw(st.sampled_from([0.0, 1e-9, -0.01, 0.1, 1.0, -5.0]))
                _get(data, target[:-1])[target[-1]] = value * factor + offset
        elif kind == "rename" and isinstance(parent, dict):
            parent[draw(TEXT.filter(bool))] = parent.pop(last)
        elif kind == "duplicate" and isinstance(parent, list):
            parent.insert(last, copy.deepcopy(parent[last]))
        elif kind == "choice":
            where = draw(st.sampled_from(sorted(CHOICES, key=str)))
            try:
                _get(data, where[:-1])[where[-1]] = draw(st.sampled_from(CHOICES[where]))
            except (KeyError, IndexError, TypeError):
                pass
    return data


def _dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, default_flow_style=None)


@st.composite
def mutated_bytes(draw):
    text = draw(st.one_of(mutated_data().map(_dump), st.just(BASE_TEXT)))
    raw = text.encode("utf-8")
    for _ in range(draw(st.integers(min_value=0, max_value=2))):
        kind = draw(st.sampled_from(["truncate", "insert", "dup-line", "del-line", "none"]))
        if kind == "truncate" and raw:
            raw = raw[:draw(st.integers(min_value=0, max_value=len(raw)))]
        elif kind == "insert":
            at = draw(st.integers(min_value=0, max_value=len(raw)))
            raw = raw[:at] + draw(st.binary(min_size=1, max_size=8)) + raw[at:]
        elif kind in ("dup-line", "del-line"):
            lines = raw.split(b"\n")
            i = draw(st.integers(min_value=0, max_value=max(0, len(lines) - 1)))
            if kind == "dup-line":
                lines.insert(i, lines[i])
            else:
                del lines[i]
            raw = b"\n".join(lines)
    return raw


def _check_outcome(content: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder, mock.patch.object(schema, "MAX_ROWS", FUZZ_MAX_ROWS):
        folder = Path(folder)
        program = folder / "prog.yaml"
        program.write_bytes(content)
        out = folder / "out.csv"
        codes = {}
        for command in ("plan", "check"):
            args = ["plan", str(program), "-o", str(out)] if command == "plan" else ["check", str(program)]
            result = runner.invoke(app, args)
            where = f"{command} on:\n{content!r}\n{result.output}"
            assert result.exception is None or isinstance(result.exception, SystemExit), (
                f"{type(result.exception).__name__}: {result.exception}\n{where}")
            assert result.exit_code in (0, 1, 2), where
            assert "Traceback" not in result.output, where
            assert "internal error" not in result.output, where
            if result.exit_code == 2:
                errors = [line for line in result.output.splitlines() if line.startswith("error: ")]
                assert errors and all(line.startswith(f"error: {program}") for line in errors), where
            if command == "plan":
                assert out.exists() == (result.exit_code == 0), where
                assert [p.name for p in folder.iterdir() if p.name.endswith(".tmp")] == [], where
            codes[command] = result.exit_code
        assert (codes["plan"] == 2) == (codes["check"] == 2), (codes, content)


FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def test_base_program_is_valid_and_plans():
    _check_outcome(BASE_TEXT.encode())
    result = runner.invoke(app, ["check", str(BASE_PATH)])
    assert result.exit_code == 0, result.output


def _variant(**changes):
    """BASE with ``section.key=value`` changes (``wp1_`` prefix: the second waypoint)."""
    data = copy.deepcopy(BASE)
    for name, value in changes.items():
        if name.startswith("wp1_"):
            data["waypoints"][1][name[4:]] = value
        else:
            section, key = name.split("__")
            data.setdefault(section, {})[key] = value
    return data


# Regression examples: each once ended in an internal error (exit 3) or a misplaced message.
@FUZZ
@example(_variant(singularity__radius=1e300))
@example(_variant(singularity__margin=2e299))
@example(_variant(planner__step=5e-324))
@example(_variant(planner__step=1e-300))
@example(_variant(wp1_duration=1e-300))
@example(_variant(wp1_duration=1e300))
@example(_variant(cart__limits=[-1e308, 1e308]))
@example(_variant(cart__max_velocity=1e-300, cart__max_acceleration=1e-300))
@example(_variant(cart__max_velocity=1e6, cart__max_acceleration=1e6))
@example(_variant(planner__alpha=1e300, planner__method="variational"))
@example(_variant(robot__mount={"xyz": [1e300, 0, 0]}))
@example(_variant(wp1_pose=[1e300, 0, 0, 0, 0, 0]))
@example(_variant(wp1_move="arc", wp1_via=[1e300, -1e300, 1e300]))
@example(_variant(wp1_joints=[0.52, 10**400, -1.7272, 0.7, -1.0, 1.5951, -0.0311]))
@given(mutated_data())
def test_mutated_programs_have_documented_outcomes(data):
    _check_outcome(_dump(data).encode("utf-8"))


@FUZZ
@given(mutated_bytes())
def test_mutated_texts_have_documented_outcomes(content):
    _check_outcome(content)
