"""URScript export (cobotplan.outputs.urscript): the script is read back by a small URScript
reader written here, which checks every line against a grammar and runs the program in Python
with recording stand-ins for servoj and the I/O functions. Its servoj targets, and the knots'
cubic Hermite re-computed with scipy, are held against the dense rows by pinocchio's forward
kinematics at every row (flange 0.1 mm, joints 1e-3 rad).

The paper program at 125 Hz (CB3 period 0.008 s): 25,001 rows. With two cart axes
(tests/data/two_axes/planar_xy.yaml) the knots read from the script, interpolated by the module's ``hermite`` (and
the script's own servoj calls), with the cart CSV's two columns, give configurations whose flange, by pinocchio's
forward kinematics of the whole chain (``robot.model7``: the two prismatic axes, then the arm), is within 0.1 mm of
the rows' flange, every arm joint within 1e-3 rad, the cart exact.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import at_rate
from scipy.interpolate import CubicHermiteSpline
from two_axes import planned, world_flange

from cobotplan.outputs.csv import NUMBER_RELATIVE_ERROR, csv_text
from cobotplan.outputs.decimate import Bound, BoundNotMet
from cobotplan.outputs.urscript import (
    DECIMALS,
    HELPER,
    KNOTS_PER_LIST,
    cart_csv_text,
    hermite,
    script_identifier,
    urscript_export,
)
from cobotplan.plan import plan_program
from cobotplan.program import load_program

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
PAPER = PROGRAMS / "paper_ur10_line.yaml"
MULTI = PROGRAMS / "ur10_multi_segment.yaml"
RATE = 125.0
PERIOD = 1.0 / RATE
FLANGE_BOUND, JOINT_BOUND = 1e-4, 1e-3


@pytest.fixture(scope="module")
def export(paper, paper_plan):
    return urscript_export(paper.trajectory, paper.velocities, paper_plan.robot, PERIOD, "paper_ur10_line")


# -- a small URScript reader -------------------------------------------------------------------------
#
#   line      := INDENT (statement | comment) | blank
#   statement := "def" NAME "(" [NAME {"," NAME}] ")" ":"   opens a block
#              | ("while" | "if") expr ":"                    opens a block
#              | "elif" expr ":" | "else" ":"                 inside an if block
#              | "end"                                        closes the innermost block
#              | "return" expr | target "=" expr | call
#   target    := NAME ["[" expr "]"]
#   expr      := binary operators, loosest first: or; and; < > <= >= == !=; + -; * /
#                over unary "not" / "-" and atoms:
#                NUMBER, STRING, True, False, NAME, NAME "[" expr "]", call, list, "(" expr ")"
#   call      := NAME "(" [arg {"," arg}] ")"        arg := [NAME "="] expr
#
# Each statement is parsed into a Python statement (the two languages agree on the meaning of
# these constructs), and the program is run with the URScript built-ins it calls replaced by
# recording functions. URScript numbers are 32-bit floats: with float32=True every number
# literal with a '.' becomes a numpy float32, so the arithmetic is done in 32 bits.

TOKEN = re.compile(r"\s*(?:(?P<num>\d+\.\d+|\d+)|(?P<str>\"[^\"\n]*\")|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
                   r"|(?P<op><=|>=|==|!=|[-+*/<>()\[\],:=]))")
BUILTINS = {
    "movej": {"a", "v", "t", "r"},
    "servoj": {"t", "lookahead_time", "gain"},
    "textmsg": set(),
    "set_standard_digital_out": set(),
    "get_standard_digital_in": set(),
    "sync": set(),
}
KEYWORDS = {"def", "end", "while", "if", "elif", "else", "return", "and", "or", "not", "True", "False"}
PRECEDENCE = [{"or"}, {"and"}, {"<", ">", "<=", ">=", "==", "!="}, {"+", "-"}, {"*", "/"}]


class ParseError(AssertionError):
    pass


def tokenize(text: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise ParseError(f"cannot read {text[pos:pos + 20]!r}")
        out.append((m.lastgroup, m.group(m.lastgroup)))
        pos = m.end()
    return out


class Statement:
    """Recursive descent over one statement's tokens, giving Python source."""

    def __init__(self, tokens, defined, number):
        self.tokens, self.i, self.defined, self.number = tokens, 0, defined, number
        self.calls: list[str] = []

    def peek(self, k=0):
        return self.tokens[self.i + k] if self.i + k < len(self.tokens) else (None, None)

    def take(self, kind=None, value=None):
        tok = self.peek()
        if tok[0] is None or (kind and tok[0] != kind) or (value and tok[1] != value):
            raise ParseError(f"expected {value or kind}, got {tok[1]!r}")
        self.i += 1
        return tok[1]

    def done(self):
        if self.i != len(self.tokens):
            raise ParseError(f"unexpected {self.peek()[1]!r}")

    def expr(self, level: int = 0) -> str:
        """Binary operators by precedence (PRECEDENCE, loosest first), left-associative."""
        if level == len(PRECEDENCE):
            return self.unary()
        left = self.expr(level + 1)
        while self.peek()[1] in PRECEDENCE[level] and self.peek()[0] in ("op", "name"):
            op = self.take()
            left = f"({left} {op} {self.expr(level + 1)})"
        return left

    def unary(self) -> str:
        if self.peek() == ("name", "not"):
            self.take()
            return f"(not {self.unary()})"
        if self.peek() == ("op", "-"):
            self.take()
            return f"(-{self.unary()})"
        return self.atom()

    def atom(self) -> str:
        kind, value = self.peek()
        if kind == "num":
            self.take()
            return self.number(value)
        if kind == "str":
            self.take()
            return value
        if (kind, value) == ("op", "("):
            self.take()
            inner = self.expr()
            self.take("op", ")")
            return f"({inner})"
        if (kind, value) == ("op", "["):
            self.take()
            items = []
            if self.peek() != ("op", "]"):
                items.append(self.expr())
                while self.peek() == ("op", ","):
                    self.take()
                    items.append(self.expr())
            self.take("op", "]")
            return "[" + ", ".join(items) + "]"
        if kind == "name":
            if value in ("True", "False"):
                self.take()
                return value
            if value in KEYWORDS:
                raise ParseError(f"keyword {value!r} in an expression")
            if self.peek(1) == ("op", "("):
                return self.call()
            self.take()
            if self.peek() == ("op", "["):
                self.take()
                index = self.expr()
                self.take("op", "]")
                return f"{value}[{index}]"
            return value
        raise ParseError(f"expected an expression, got {value!r}")

    def call(self) -> str:
        name = self.take("name")
        if name not in BUILTINS and name not in self.defined:
            raise ParseError(f"call of unknown function {name!r}")
        self.take("op", "(")
        args, keyed = [], False
        if self.peek() != ("op", ")"):
            while True:
                if self.peek()[0] == "name" and self.peek(1) == ("op", "="):
                    key = self.take()
                    self.take("op", "=")
                    if name in BUILTINS and key not in BUILTINS[name]:
                        raise ParseError(f"{name}() has no argument {key!r}")
                    args.append(f"{key}={self.expr()}")
                    keyed = True
                else:
                    if keyed:
                        raise ParseError("positional argument after a keyword argument")
                    args.append(self.expr())
                if self.peek() != ("op", ","):
                    break
                self.take()
        self.take("op", ")")
        self.calls.append(name)
        return f"{name}({', '.join(args)})"


def read_script(text: str, float32: bool = False) -> dict:
    """Check every line against the grammar and the blocks' nesting; return the Python program and facts."""
    number = (lambda v: f"F({v})" if "." in v else v) if float32 else (lambda v: v)
    stack: list[str] = []
    defined: dict[str, list[str]] = {}
    python, lists, top_calls = [], {}, []
    for line_no, raw in enumerate(text.split("\n"), start=1):
        body = raw.strip()
        if not body or body.startswith("#"):
            continue
        if "\t" in raw:
            raise ParseError(f"line {line_no}: tab")
        indent = len(raw) - len(raw.lstrip(" "))
        tokens = tokenize(body)
        st = Statement(tokens, defined, number)
        head = tokens[0]
        depth = len(stack)
        try:
            if head == ("name", "end"):
                st.take()
                st.done()
                if not stack:
                    raise ParseError("'end' without a block")
                stack.pop()
                depth -= 1
                code = None
            elif head in (("name", "elif"), ("name", "else")):
                if not stack or stack[-1] != "if":
                    raise ParseError(f"{head[1]!r} outside an if block")
                st.take()
                code = f"elif {st.expr()}:" if head[1] == "elif" else "else:"
                st.take("op", ":")
                st.done()
                depth -= 1
            elif head == ("name", "def"):
                st.take()
                name = st.take("name")
                st.take("op", "(")
                params = []
                if st.peek() != ("op", ")"):
                    params.append(st.take("name"))
                    while st.peek() == ("op", ","):
                        st.take()
                        params.append(st.take("name"))
                st.take("op", ")")
                st.take("op", ":")
                st.done()
                if name in BUILTINS or name in KEYWORDS:
                    raise ParseError(f"def of reserved name {name!r}")
                defined[name] = params
                stack.append("def")
                code = f"def {name}({', '.join(params)}):"
            elif head in (("name", "while"), ("name", "if")):
                st.take()
                code = f"{head[1]} {st.expr()}:"
                st.take("op", ":")
                st.done()
                stack.append(head[1])
            elif head == ("name", "return"):
                if "def" not in stack:
                    raise ParseError("return outside a function")
                st.take()
                code = f"return {st.expr()}"
                st.done()
            elif head[0] == "name" and head[1] not in KEYWORDS and st.peek(1) in (("op", "="), ("op", "[")):
                name = st.take("name")
                target = name
                if st.peek() == ("op", "["):
                    st.take()
                    target = f"{name}[{st.expr()}]"
                    st.take("op", "]")
                st.take("op", "=")
                start = st.i
                value = st.expr()
                st.done()
                if st.tokens[start] == ("op", "[") and target == name:
                    lists[name] = tokens[start:]
                code = f"{target} = {value}"
            elif head[0] == "name" and st.peek(1) == ("op", "("):
                code = st.call()
                st.done()
                if not stack:
                    top_calls.append(head[1])
            else:
                raise ParseError(f"not a statement: {body[:40]!r}")
        except ParseError as exc:
            raise ParseError(f"line {line_no}: {exc}: {raw[:80]!r}") from None
        if indent != 2 * depth:
            raise ParseError(f"line {line_no}: indented {indent}, expected {2 * depth}: {raw[:60]!r}")
        if code is not None:
            python.append("    " * depth + code)
    if stack:
        raise ParseError(f"unclosed blocks at the end: {stack}")
    return {"python": "\n".join(python) + "\n", "defined": defined, "lists": lists, "top_calls": top_calls}


def list_values(tokens) -> list[str]:
    """The literal items of a flat list's tokens (numbers with an optional leading minus)."""
    text = "".join(v if k != "name" else f" {v} " for k, v in tokens)
    assert text[0] == "[" and text[-1] == "]"
    return [item.strip() for item in text[1:-1].split(",")]


def run_script(text: str, float32: bool = False, inputs=lambda n: True) -> list[tuple]:
    """Run the program; return the built-in calls in order: (name, args, kwargs)."""
    found = read_script(text, float32)
    calls: list[tuple] = []

    def recorder(name, result=None):
        def record(*args, **kwargs):
            calls.append((name, args, kwargs))
            return result(*args) if result else None
        return record

    env = {name: recorder(name) for name in BUILTINS}
    env["get_standard_digital_in"] = recorder("get_standard_digital_in", inputs)
    env["F"] = np.float32
    exec(compile(found["python"], "<urscript>", "exec"), env)
    return calls


def flange_positions(robot, arm: np.ndarray) -> np.ndarray:
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.flange)
    out = np.empty((len(arm), 3))
    for k, q in enumerate(arm):
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        out[k] = data.oMf[fid].translation
    return out


def assert_within_bound(robot, got: np.ndarray, dense: np.ndarray, flange=FLANGE_BOUND, joint=JOINT_BOUND):
    assert got.shape == dense.shape
    joint_err = np.abs(got - dense).max()
    flange_err = np.linalg.norm(flange_positions(robot, got) - flange_positions(robot, dense), axis=1).max()
    assert joint_err <= joint, joint_err
    assert flange_err <= flange, flange_err
    return flange_err, joint_err


def knots_of(text: str):
    """Knot times [periods], positions and velocities read back from the script's lists."""
    lists = read_script(text)["lists"]
    chunks = sorted({int(m.group(1)) for m in (re.fullmatch(r"cb_[kqv](\d+)", n) for n in lists) if m})
    u, q, v = [], [], []
    for c in chunks:
        ku = [float(x) for x in list_values(lists[f"cb_k{c}"])]
        kq = np.array([float(x) for x in list_values(lists[f"cb_q{c}"])]).reshape(-1, 6)
        kv = np.array([float(x) for x in list_values(lists[f"cb_v{c}"])]).reshape(-1, 6)
        assert len(ku) == len(kq) == len(kv) <= KNOTS_PER_LIST
        if u:  # consecutive lists share their boundary knot
            assert ku[0] == u[-1][-1] and np.array_equal(kq[0], q[-1][-1]) and np.array_equal(kv[0], v[-1][-1])
            ku, kq, kv = ku[1:], kq[1:], kv[1:]
        u.append(np.array(ku))
        q.append(kq)
        v.append(kv)
    return np.concatenate(u), np.vstack(q), np.vstack(v)


def servoj_targets(calls) -> tuple[np.ndarray, list[dict]]:
    servo = [c for c in calls if c[0] == "servoj"]
    return np.array([[float(x) for x in c[1][0]] for c in servo]), [c[2] for c in servo]


# -- the reader itself -------------------------------------------------------------------------------


def test_reader_rejects_broken_scripts():
    good = ("def p():\n  x = [1.0, 2.0]\n  x[1] = -x[0] * 2.0 + 1.0\n  while not get_standard_digital_in(1):\n"
            "    sync()\n  end\n  if x[1] > 0.0:\n    sync()\n  else:\n    sync()\n  end\nend\np()\n")
    read_script(good)
    assert [c[0] for c in run_script(good)] == ["get_standard_digital_in", "sync"]
    for bad in ("def p():\n  sync()\n",                       # unclosed def
                "def p():\n  sync()\nend\nend\n",             # end without a block
                "def p():\n  servoj([1.0], speed=2)\nend\n",  # unknown keyword argument
                "def p():\n  movel([1.0])\nend\n",            # unknown function
                "def p():\n  x = [1.0, 2.0\nend\n",           # unbalanced list
                "def p():\nsync()\nend\n",                    # wrong indentation
                "def p():\n  x = 1.0 +\nend\n",               # incomplete expression
                "return 1.0\n",                               # return outside a function
                "def p():\n  else:\nend\n"):                  # else outside if
        with pytest.raises(ParseError):
            read_script(bad)


# -- the paper program -------------------------------------------------------------------------------


def test_script_is_valid_urscript(export):
    found = read_script(export.text)
    assert list(found["defined"]) == ["paper_ur10_line", HELPER]
    assert found["defined"][HELPER] == ["r", "kk", "qq", "vv", "n"]
    assert found["top_calls"] == ["paper_ur10_line"]
    lines = export.text.rstrip("\n").split("\n")
    assert lines[-1] == "paper_ur10_line()" and lines[-2] == "end"
    # every list holds floats only (URScript lists hold one type), at most KNOTS_PER_LIST knots
    for name, tokens in found["lists"].items():
        items = list_values(tokens)
        assert all(re.fullmatch(r"-?\d+\.\d+", x) for x in items), name
        assert len(items) <= 6 * KNOTS_PER_LIST


def test_script_targets_are_the_rows_within_the_bound(export, paper, paper_plan):
    """Run the script: one servoj per period, row k's target at the k-th call, within the bound by FK."""
    calls = run_script(export.text)
    targets, kwargs = servoj_targets(calls)
    traj = paper.trajectory
    assert len(targets) == len(traj.times) - 1 == export.servoj_calls  # rows 1..N-1; row 0 by movej
    assert all(k == {"t": PERIOD, "lookahead_time": 0.1, "gain": 300} for k in kwargs)
    flange, joint = assert_within_bound(paper_plan.robot, targets, traj.joints[1:, 1:])
    assert flange > 0.5 * FLANGE_BOUND  # the knots are few: the bound is used, not met by copying rows
    # the loop's targets are the cubic Hermite of the knots it holds (scipy's), at each row's time
    u, q, v = knots_of(export.text)
    np.testing.assert_allclose(targets, CubicHermiteSpline(u * PERIOD, q, v)(traj.times[1:]), rtol=0, atol=1e-9)
    # the movej goes to row 0 (exactly, up to the written decimals), the start signal just before the first servoj
    names = [c[0] for c in calls]
    movej = calls[names.index("movej")]
    np.testing.assert_allclose(movej[1][0], traj.joints[0, 1:], atol=0.5 * 10.0**-DECIMALS)
    first = names.index("servoj")
    assert calls[first - 1] == ("set_standard_digital_out", (0, True), {})
    assert names.index("movej") < first - 1
    assert calls[-2] == ("set_standard_digital_out", (0, False), {})
    assert names[0] == "textmsg" and names[-1] == "textmsg" and names[1] == "set_standard_digital_out"


def test_script_in_32_bit_arithmetic_stays_within_the_bound(export, paper, paper_plan):
    targets, _ = servoj_targets(run_script(export.text, float32=True))
    assert_within_bound(paper_plan.robot, targets, paper.trajectory.joints[1:, 1:])


def test_knots_read_back_and_interpolated_by_scipy_meet_the_bound(export, paper, paper_plan):
    """The knots in the lists, as a cubic Hermite (scipy) over the dense times, by FK at every row."""
    u, q, v = knots_of(export.text)
    traj = paper.trajectory
    assert u[0] == 0.0 and u[-1] == traj.times[-1] / PERIOD
    rows = np.rint(u).astype(int)
    np.testing.assert_allclose(q, traj.joints[rows, 1:], atol=0.5 * 10.0**-DECIMALS + 1e-15)
    np.testing.assert_allclose(v, paper.velocities[rows, 1:], atol=0.5 * 10.0**-DECIMALS + 1e-15)
    assert set(traj.waypoint_rows) <= set(rows.tolist())
    spline = CubicHermiteSpline(u * PERIOD, q, v)
    assert_within_bound(paper_plan.robot, spline(traj.times), traj.joints[:, 1:])


@pytest.mark.parametrize("rate", [125.0, 500.0])
def test_paper_script_is_under_100_kB(paper_plan, rate):
    r = at_rate(paper_plan, rate, velocities=True)
    ex = urscript_export(r.trajectory, r.velocities, paper_plan.robot, 1.0 / rate, "paper")
    size = len(ex.text.encode())
    print(f"paper at {rate:g} Hz: {size} bytes, {len(ex.knots.rows)} knots, {ex.decimation.deviation.describe()}, "
          f"32-bit: {ex.controller_deviation.describe()}")
    assert size < 100_000
    assert ex.servoj_calls == len(r.trajectory.times) - 1
    assert ex.decimation.deviation.flange <= FLANGE_BOUND and ex.controller_deviation.flange <= FLANGE_BOUND


# -- options -------------------------------------------------------------------------------------------


def test_servoj_options_and_no_start_signal(paper, paper_plan):
    ex = urscript_export(paper.trajectory, paper.velocities, paper_plan.robot, PERIOD, "paper",
                         lookahead_time=0.03, gain=1000, start_output=None)
    calls = run_script(ex.text)
    names = {c[0] for c in calls}
    assert "set_standard_digital_out" not in names
    _, kwargs = servoj_targets(calls)
    assert all(k == {"t": PERIOD, "lookahead_time": 0.03, "gain": 1000} for k in kwargs)
    assert "No start signal" in ex.text


def test_servoj_t_of_two_periods(paper, paper_plan):
    """t = 2 periods: a servoj every other row; the targets are the even rows, within the bound."""
    ex = urscript_export(paper.trajectory, paper.velocities, paper_plan.robot, PERIOD, "paper",
                         servoj_t=2 * PERIOD, start_output=3)
    calls = run_script(ex.text)
    targets, kwargs = servoj_targets(calls)
    traj = paper.trajectory
    n = len(traj.times)
    assert len(targets) == math.ceil((n - 1) / 2) == ex.servoj_calls
    assert all(k["t"] == 2 * PERIOD for k in kwargs)
    rows = np.minimum(2 * np.arange(1, len(targets) + 1), n - 1)
    assert_within_bound(paper_plan.robot, targets, traj.joints[rows, 1:])
    assert all(r % 2 == 0 or r == n - 1 for r in ex.knots.rows.tolist())
    assert ("set_standard_digital_out", (3, True), {}) in calls


def test_many_knots_fill_several_lists():
    """A tight bound needs more knots than a list holds: consecutive lists share a knot and the loop
    goes through them all, within that bound."""
    plan = plan_program(load_program(PROGRAMS / "ur5_fast_pass.yaml"))
    r = at_rate(plan, RATE, velocities=True)
    tight = Bound(flange=5e-6, joint=5e-5)
    ex = urscript_export(r.trajectory, r.velocities, plan.robot, PERIOD, "fast", bound=tight)
    assert len(ex.knots.rows) > KNOTS_PER_LIST
    found = read_script(ex.text)
    assert len([n for n in found["lists"] if n.startswith("cb_k")]) == math.ceil(
        (len(ex.knots.rows) - 1) / (KNOTS_PER_LIST - 1)) >= 2
    u, _, _ = knots_of(ex.text)
    np.testing.assert_array_equal(u, ex.knots.u)
    targets, _ = servoj_targets(run_script(ex.text))
    assert_within_bound(plan.robot, targets, r.trajectory.joints[1:, 1:], tight.flange, tight.joint)
    targets, _ = servoj_targets(run_script(ex.text, float32=True))
    assert_within_bound(plan.robot, targets, r.trajectory.joints[1:, 1:], tight.flange, tight.joint)
    with pytest.raises(ValueError, match="32-bit"):
        urscript_export(r.trajectory, r.velocities, plan.robot, PERIOD, "fast", bound=Bound(flange=1e-6))


def test_short_last_interval_and_ready_handshake():
    """Rows at 300/7 Hz on the multi-segment program: the end (50 s) is not a multiple of the
    period; the last target is the final row. With ready_input the script waits for the input."""
    rate = 300.0 / 7.0
    plan = plan_program(load_program(MULTI))
    r = at_rate(plan, rate, velocities=True)
    assert r.ok, r.failures
    ex = urscript_export(r.trajectory, r.velocities, plan.robot, 1.0 / rate, "multi", ready_input=1, start_output=2)
    assert "while not get_standard_digital_in(1):" in ex.text
    waits = iter([False, False, True])
    calls = run_script(ex.text, inputs=lambda n: next(waits))
    names = [c[0] for c in calls]
    assert names.count("get_standard_digital_in") == 3 and names.count("sync") == 2
    assert names.index("sync") < names.index("servoj")
    targets, _ = servoj_targets(calls)
    traj = r.trajectory
    assert len(targets) == len(traj.times) - 1
    assert_within_bound(plan.robot, targets, traj.joints[1:, 1:])
    np.testing.assert_allclose(targets[-1], traj.joints[-1, 1:], atol=1e-7)


def test_bad_rows_and_options_are_refused(paper, paper_plan):
    traj, vel, robot = paper.trajectory, paper.velocities, paper_plan.robot
    plan_rows = paper_plan.trajectory
    with pytest.raises(ValueError, match="not sampled at the period"):  # the planner's 39.5 ms rows
        urscript_export(plan_rows, np.zeros_like(plan_rows.joints), robot, PERIOD, "paper")
    with pytest.raises(ValueError, match="not sampled at the period"):  # 125 Hz rows, 500 Hz period
        urscript_export(traj, vel, robot, 0.002, "paper")
    for kw, words in (({"lookahead_time": 0.01}, "lookahead_time"), ({"lookahead_time": 0.5}, "lookahead_time"),
                      ({"gain": 50}, "gain"), ({"gain": 5000}, "gain"), ({"start_output": 8}, "start_output"),
                      ({"ready_input": -1}, "ready_input"), ({"servoj_t": 1.5 * PERIOD}, "whole number"),
                      ({"servoj_t": 0.3}, "whole number"), ({"servoj_t": 0.0}, "whole number")):
        with pytest.raises(ValueError, match=words):
            urscript_export(traj, vel, robot, PERIOD, "paper", **kw)
    with pytest.raises(ValueError, match="shape"):
        urscript_export(traj, vel[:, :3], robot, PERIOD, "paper")
    for name in ("paper-ur10-line", "2paper", "end", "servoj", "", "cb_x"):
        with pytest.raises(ValueError, match="identifier"):
            urscript_export(traj, vel, robot, PERIOD, name)
    assert script_identifier("paper-ur10-line") == "paper_ur10_line"
    assert script_identifier("2x") == "p_2x" and script_identifier("end") == "end_program"
    assert script_identifier("cb_play") == "cb_play_program"


def test_an_impossible_bound_is_reported(paper, paper_plan):
    """Velocities that are not the rows' derivatives: even adjacent knots 0.2 s apart break the bound."""
    with pytest.raises(BoundNotMet, match="between rows 0 and 25 already breaks the bound"):
        urscript_export(paper.trajectory, 10 * paper.velocities, paper_plan.robot, PERIOD, "paper", servoj_t=0.2)


# -- the cart CSV ------------------------------------------------------------------------------------


def read_csv(text: str):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_cart_csv_has_the_same_timestamps(paper):
    traj = paper.trajectory
    text = cart_csv_text(traj)
    header, rows = read_csv(text)
    assert header == ["t", "cart"]
    full = list(csv.reader(io.StringIO(csv_text(traj))))
    cart = list(csv.reader(io.StringIO(text)))
    assert len(cart) == len(full) == 25_002
    assert [r[0] for r in cart[1:]] == [r[0] for r in full[1:]]  # the same text, row by row
    assert [r[1] for r in cart[1:]] == [r[1] for r in full[1:]]
    np.testing.assert_allclose(rows[:, 1], traj.joints[:, 0], rtol=NUMBER_RELATIVE_ERROR, atol=0)


def test_cart_csv_delay_shifts_every_timestamp(paper):
    traj = paper.trajectory
    _, rows = read_csv(cart_csv_text(traj, 0.1))
    np.testing.assert_allclose(rows[:, 0], traj.times + 0.1, rtol=0, atol=1e-12)
    assert rows[0, 0] == 0.1 and np.all(np.diff(rows[:, 0]) > 0)
    np.testing.assert_allclose(rows[:, 1], traj.joints[:, 0], rtol=NUMBER_RELATIVE_ERROR, atol=0)
    for bad in (-0.01, 1.5):
        with pytest.raises(ValueError, match="cart delay"):
            cart_csv_text(traj, bad)


# -- two cart axes (tests/data/two_axes/planar_xy.yaml) ---------------------------------------------------------


def test_the_program_moves_both_axes():
    """The cases below mean something only if the carriage really moves in x and in y."""
    result = planned(125.0)
    traj = result.trajectory
    assert traj.cart_names == ("cart_x", "cart_y") and traj.joints.shape == (2001, 8)
    assert result.robot.axes == 2
    assert np.ptp(traj.joints[:, 0]) > 0.5 and np.ptp(traj.joints[:, 1]) > 0.2
    # the whole chain's FK is the robot's own world FK (both axes translate the carriage)
    np.testing.assert_allclose(world_flange(result.robot, traj.joints[::50]),
                               result.robot.flange_positions_world(traj.joints[::50]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("rate", [125.0, 500.0])
def test_urscript_knots_and_cart_csv_rebuild_the_rows(rate):
    result = planned(rate)
    traj, vel, robot = result.trajectory, result.rate.velocities, result.robot
    period = 1.0 / rate
    export = urscript_export(traj, vel, robot, period, "planar_xy")
    delay = 0.1
    header, cart_rows = read_csv(cart_csv_text(traj, delay))
    assert header == ["t", "cart_x", "cart_y"]
    n = len(traj.times)
    assert cart_rows.shape == (n, 3)
    np.testing.assert_allclose(cart_rows[:, 0] - delay, traj.times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cart_rows[:, 1:], traj.joints[:, :2], rtol=NUMBER_RELATIVE_ERROR, atol=0)  # every row

    # the knots as written in the script, through the module's interpolation contract
    u, q, v = knots_of(export.text)
    assert u[0] == 0 and u[-1] == n - 1 and np.all(np.diff(u) > 0)
    rows = np.arange(n, dtype=float)
    i = np.clip(np.searchsorted(u, rows, side="left") - 1, 0, len(u) - 2)
    arm = hermite(u[i, None], u[i + 1, None], q[i], q[i + 1], v[i], v[i + 1], rows[:, None], period)
    rebuilt = np.column_stack([cart_rows[:, 1:], arm])
    joint_err = np.abs(arm - traj.joints[:, 2:]).max()
    flange_err = np.linalg.norm(world_flange(robot, rebuilt) - world_flange(robot, traj.joints), axis=1).max()
    assert joint_err <= JOINT_BOUND and flange_err <= FLANGE_BOUND, (joint_err, flange_err)
    assert flange_err > 0.5 * FLANGE_BOUND  # few knots: the bound is used
    # the script's own loop sends those targets: servoj call j is the row j
    targets, _ = servoj_targets(run_script(export.text))
    assert len(targets) == n - 1 == export.servoj_calls
    np.testing.assert_allclose(targets, arm[1:], rtol=0, atol=1e-12)
    # the check needs the y column: with y held at its first value the flange is far off
    held = rebuilt.copy()
    held[:, 1] = rebuilt[0, 1]
    assert np.linalg.norm(world_flange(robot, held) - world_flange(robot, traj.joints), axis=1).max() > 0.1
    print(f"two axes at {rate:g} Hz: {len(u)} knots, {len(export.text.encode())} bytes, flange "
          f"{flange_err * 1000:.4f} mm (world, both axes), joints {joint_err:.2e} rad")


def test_cart_csv_is_the_trajectory_csv_columns():
    traj = planned(125.0).trajectory
    cart = list(csv.reader(io.StringIO(cart_csv_text(traj))))
    full = list(csv.reader(io.StringIO(csv_text(traj))))
    assert full[0][:3] == cart[0] == ["t", "cart_x", "cart_y"]
    assert [r[:3] for r in full[1:]] == cart[1:]  # the same text, row by row
