"""Controller export for UR arms: a URScript program that interpolates knots, and a CSV for the cart.

UR controllers drive the six arm joints only; the cart is an external axis with its
own drive. From a trajectory sampled at the controller period (see
``plan_program(..., rate_hz=, velocities=True)``: 500 Hz for e-Series,
125 Hz for CB3) come two files:

- :func:`urscript_export`: a URScript program that holds a few knots (positions and
  velocities of the arm joints at chosen rows) and a loop that interpolates them at
  servoj's own period and calls servoj once per period;
- :func:`cart_csv_text`: the cart's rows at every row, for its drive: ``t,cart`` [s, m] on a
  rail, ``t,cart_x,cart_y`` [s, m, m] on a planar cart or gantry (``cart.axes: [x, y]``; one
  drive per axis, or one two-axis drive, replays its columns from the same start signal).

The interpolation (the contract): between knots (u0, q0, v0) and (u1, q1, v1), where
u counts controller periods P from the start, the target at u is the cubic Hermite

    d = u1 - u0,  s = min((u - u0) / d, 1),  h = d * P
    w1 = s * s * (3 - 2 * s),  w2 = s * (1 - s) * (1 - s) * h,  w3 = s * s * (s - 1) * h
    q = q0 + (q1 - q0) * w1 + v0 * w2 + v1 * w3

evaluated in this order by :func:`hermite` here and by the script's ``cb_play``. The
knots are chosen by :func:`cobotplan.outputs.decimate.decimate` so that this target stays
within the bound (flange 0.1 mm, joints 1e-3 rad by default) of every dense row, checked
by forward kinematics in the carriage frame (the cart CSV carries every row exactly, so the
flange's world position, carriage plus cart on every axis, deviates by as much) with the
knot values exactly as written (positions and velocities
rounded to :data:`DECIMALS` decimals). URScript numbers are 32-bit floats: the loop
counts periods in whole numbers (exact in a float up to 2^24 periods, 9 hours at 500 Hz)
and the rounding of its arithmetic is about 1e-7 rad.

Script layout::

    def NAME():
      textmsg("cobotplan NAME: K knots, J servoj steps of T s, E s")
      set_standard_digital_out(OUT, False)          # start signal low while getting ready
      def cb_play(r, kk, qq, vv, n):                 # plays one list of n knots, returns r
        ...                                          # while r < kk[n - 1]: r = r + M; servoj(...)
      end
      cb_k0 = [u, ...]                               # knot times [periods], KNOTS_PER_LIST knots a list
      cb_q0 = [q1, ..., q6, q1, ...]                 # knot positions [rad], 6 per knot
      cb_v0 = [...]                                  # knot velocities [rad/s], 6 per knot
      ...                                            # cb_k1, cb_q1, cb_v1 ...: consecutive lists share a knot
      movej([knot 0], a=0.5, v=0.25)                 # to the first row, at rest
      # (ready_input=n only:) while not get_standard_digital_in(n): sync() end
      set_standard_digital_out(OUT, True)            # start signal: t = 0
      r = 0.0
      r = cb_play(r, cb_k0, cb_q0, cb_v0, 50)
      ...
      set_standard_digital_out(OUT, False)
      textmsg("cobotplan NAME: done")
    end
    NAME()

servoj's ``t`` is a whole number M of controller periods (default one); servoj blocks
for t, so the target sent at the j-th call is the interpolation at u = j * M, due at
t = j * M * P, and the last is the final row. Lists: URScript documents no largest list
length, but a list's capacity is fixed when it is made (no heap allocation at run time)
and lists hold one type; the script keeps each list to :data:`KNOTS_PER_LIST` knots
(300 numbers) of floats only, and passes them to ``cb_play`` one list at a time.

Starting the two drives together: before the run the cart drive moves to the first row
of its CSV and waits for a rising edge of the robot's standard digital output
``start_output`` (or for a start of its own when that is None); with ``ready_input=n``
the script in turn waits until the cart drive reports ready on standard digital input n.
The script moves the arm to the first knot with ``movej`` (the arm is then at rest),
sets the output high and calls servoj in the same controller cycle: that edge is t = 0.
servoj's lookahead filter makes the arm lag its targets by about ``lookahead_time``
(34 ms was measured at 0.03 s), so the cart CSV's timestamps are t + ``cart_delay``
(positive: the cart's row for t is due that long after the edge; default in the command
line: the lookahead time). The output goes low again after the last servoj. Joints are
in rad in the model's order (base, shoulder, elbow, wrist 1..3).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..plan import Trajectory
from ..program.units import SI
from ..robot import Robot
from ..verify import Bounds
from .csv import format_timed
from .decimate import DEFAULT_BOUND, Bound, BoundNotMet, Decimation, Deviation, Reference, decimate

#: servoj's documented ranges (URScript manual): lookahead_time [s] and gain.
LOOKAHEAD_RANGE = (0.03, 0.2)
GAIN_RANGE = (100.0, 2000.0)
DEFAULT_LOOKAHEAD = 0.1
DEFAULT_GAIN = 300.0
#: Standard digital output that starts the cart drive, and the numbers of standard I/O.
DEFAULT_START_OUTPUT = 0
DIGITAL_RANGE = (0, 7)
#: Longest servoj t [s]: the top of the lookahead range (targets further apart than the
#: filter's window make the arm creep from one to the next).
SERVOJ_T_MAX = 0.2
#: Cart delay range [s] (t + delay is the cart CSV's timestamp).
CART_DELAY_RANGE = (0.0, 1.0)
#: Row times within this many periods (times max(1, k)) of k * period count as on the grid.
PERIOD_TOLERANCE = 1e-9
#: Default speed [rad/s] and acceleration [rad/s^2] of the movej to the first row.
APPROACH_SPEED = 0.25
APPROACH_ACCELERATION = 0.5
#: Decimals of the knot positions [rad] and velocities [rad/s] written (1e-7 rad is finer
#: than a 32-bit float holds near pi).
DECIMALS = 7
#: Knots per URScript list.
KNOTS_PER_LIST = 50
#: Part of the bound [m, rad] kept for the controller's 32-bit arithmetic: a few float
#: ulps (4.8e-7 rad near 2 pi) over the loop's operations; 1.4e-7 rad was measured.
FLOAT32_MARGIN = 2e-6
#: Name of the script's player function and the prefix of its lists.
HELPER = "cb_play"
PREFIX = "cb_"

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: Words a program name may not be: URScript keywords and the functions the script uses.
RESERVED = frozenset({
    "def", "end", "if", "elif", "else", "while", "return", "global", "local", "thread", "run",
    "join", "kill", "halt", "break", "continue", "pass", "and", "or", "not", "xor", "True", "False",
    "servoj", "movej", "textmsg", "sync", "sleep", "stopj", "set_standard_digital_out",
    "get_standard_digital_in", HELPER,
})


def script_identifier(name: str) -> str:
    """A valid URScript program name from ``name`` (e.g. ``paper-ur10-line`` -> ``paper_ur10_line``)."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name.strip()) or "program"
    if ident[0].isdigit():
        ident = "p_" + ident
    if ident in RESERVED or ident.startswith(PREFIX):
        ident += "_program"
    return ident


# -- option checks (the command line reports them against its options) ------------------------


def check_lookahead(lookahead_time: float) -> None:
    """Raise ValueError unless ``lookahead_time`` [s] is in servoj's range."""
    if not LOOKAHEAD_RANGE[0] <= lookahead_time <= LOOKAHEAD_RANGE[1]:
        raise ValueError(f"lookahead_time must be in [{LOOKAHEAD_RANGE[0]:g}, {LOOKAHEAD_RANGE[1]:g}] s, "
                         f"got {lookahead_time:g}")


def check_gain(gain: float) -> None:
    """Raise ValueError unless ``gain`` is in servoj's range."""
    if not GAIN_RANGE[0] <= gain <= GAIN_RANGE[1]:
        raise ValueError(f"gain must be in [{GAIN_RANGE[0]:g}, {GAIN_RANGE[1]:g}], got {gain:g}")


def check_digital(number: int | None, what: str) -> None:
    """Raise ValueError unless ``number`` is None or a standard digital I/O number."""
    lo, hi = DIGITAL_RANGE
    if number is not None and (isinstance(number, bool) or not isinstance(number, int) or not lo <= number <= hi):
        raise ValueError(f"{what} must be a standard digital I/O number {lo}..{hi}, got {number!r}")


def servo_steps(servoj_t: float, period_s: float) -> int:
    """servoj's t as a whole number of periods; ValueError unless it is one, within (0, SERVOJ_T_MAX]."""
    m = round(servoj_t / period_s) if math.isfinite(servoj_t) and servoj_t > 0 else 0
    if m < 1 or abs(servoj_t / period_s - m) > 1e-6 or servoj_t > SERVOJ_T_MAX + 1e-12:
        raise ValueError(f"servoj t must be a whole number of controller periods ({period_s:g} s) "
                         f"up to {SERVOJ_T_MAX:g} s, got {servoj_t:g} s")
    return m


def check_cart_delay(delay_s: float) -> None:
    """Raise ValueError unless the cart delay [s] is in :data:`CART_DELAY_RANGE`."""
    if not CART_DELAY_RANGE[0] <= delay_s <= CART_DELAY_RANGE[1]:
        raise ValueError(f"the cart delay must be in [{CART_DELAY_RANGE[0]:g}, {CART_DELAY_RANGE[1]:g}] s, "
                         f"got {delay_s:g}")


# -- the interpolation ---------------------------------------------------------------------------


def hermite(u0, u1, q0, q1, v0, v1, u, period):
    """The script's target at u [periods] between knots (u0, q0, v0) and (u1, q1, v1) (module docstring).

    Broadcasts like numpy; evaluates in the script's order, in the arrays' precision
    (pass float32 arrays to reproduce a controller's 32-bit arithmetic).
    """
    d = u1 - u0
    s = np.minimum((u - u0) / d, 1.0)
    h = d * period
    w1 = s * s * (3.0 - 2.0 * s)
    w2 = s * (1.0 - s) * (1.0 - s) * h
    w3 = s * s * (s - 1.0) * h
    return q0 + (q1 - q0) * w1 + v0 * w2 + v1 * w3


def _number(x: float) -> str:
    """``x`` in plain positional notation (no exponent), round-trip exact."""
    text = repr(float(x))
    if "e" in text or "E" in text:
        text = np.format_float_positional(float(x), unique=True, trim="0")
    return "0.0" if text in ("-0.0", "0") else text


def _fixed(values: np.ndarray) -> list[str]:
    """Values already rounded to :data:`DECIMALS` decimals, written with them (trailing zeros cut)."""
    out = []
    for x in values.tolist():
        text = f"{x:.{DECIMALS}f}".rstrip("0")
        text = text + "0" if text.endswith(".") else text
        out.append("0.0" if text == "-0.0" else text)
    return out


def _gain(gain: float) -> str:
    return str(int(gain)) if float(gain).is_integer() else _number(gain)


def _row_coordinates(times: np.ndarray, period: float) -> np.ndarray:
    """Row times in periods (whole numbers; the last row may come earlier than a whole period).

    Raises ValueError unless the rows are at k * period.
    """
    if len(times) < 2:
        raise ValueError("the trajectory needs at least two rows")
    k = np.arange(len(times))
    ratio = times / period
    off = np.abs(ratio - k) > PERIOD_TOLERANCE * np.maximum(1.0, k)
    u = k.astype(float)
    if off[-1] and not off[:-1].any():
        gap = times[-1] - times[-2]
        if 0.0 < gap < period:  # the program's end, not a multiple of the period
            off[-1] = False
            u[-1] = float(ratio[-1])
    if off.any():
        i = int(np.argmax(off))
        raise ValueError(f"the trajectory is not sampled at the period {period:g} s: row {i} is at "
                         f"t = {times[i]!r} s, expected {i * period!r} s (resample it at {1 / period:g} Hz)")
    return u


@dataclass(frozen=True)
class ServoKnots:
    """The knots the script holds, exactly as written.

    Attributes:
        rows: Their row indices in the dense trajectory.
        u: Their times in controller periods (whole numbers but maybe the last).
        positions: Arm joints (K, 6) [rad], rounded to :data:`DECIMALS` decimals.
        velocities: Arm joint speeds (K, 6) [rad/s], rounded likewise.
        period: The controller period P [s].
    """

    rows: np.ndarray
    u: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    period: float

    def targets(self, u: np.ndarray, dtype=np.float64) -> np.ndarray:
        """The script's targets (len(u), 6) at times ``u`` [periods] (u >= 0), computed in ``dtype``
        (np.float32: as a controller with 32-bit numbers does)."""
        k = np.clip(np.searchsorted(self.u, np.asarray(u, dtype=float), side="left") - 1, 0, len(self.u) - 2)
        knot_u, q, v = (np.asarray(x, dtype=dtype) for x in (self.u, self.positions, self.velocities))
        return hermite(knot_u[k, None], knot_u[k + 1, None], q[k], q[k + 1], v[k], v[k + 1],
                       np.asarray(u, dtype=dtype)[:, None], dtype(self.period)).astype(float)


@dataclass(frozen=True)
class URScriptExport:
    """A URScript program and what it was made of.

    Attributes:
        text: The program.
        knots: The knots it holds.
        decimation: The knots' rows and their deviation, measured on every dense row.
        controller_deviation: The same with the loop's arithmetic in 32-bit floats.
        servo_steps: servoj's t in controller periods (M).
        servoj_calls: Number of servoj calls (J).
    """

    text: str
    knots: ServoKnots
    decimation: Decimation
    controller_deviation: Deviation
    servo_steps: int
    servoj_calls: int


def urscript_export(traj: Trajectory, velocities: np.ndarray, robot: Robot, period_s: float, program_name: str,
                    servoj_t: float | None = None, lookahead_time: float = DEFAULT_LOOKAHEAD,
                    gain: float = DEFAULT_GAIN, start_output: int | None = DEFAULT_START_OUTPUT,
                    ready_input: int | None = None, bound: Bound = DEFAULT_BOUND,
                    approach_speed: float = APPROACH_SPEED,
                    approach_acceleration: float = APPROACH_ACCELERATION,
                    keep: Bounds | None = None) -> URScriptExport:
    """A URScript program that interpolates knots of ``traj``'s arm joints (module docstring).

    Args:
        traj: Rows at t = k * ``period_s`` (the last row may be closer to its predecessor:
            the program's end); the cart columns are ignored (see :func:`cart_csv_text`).
        velocities: The rows' time derivatives (N, columns) [m/s, rad/s] (exact ones from
            ``plan_program(..., rate_hz=, velocities=True)``).
        robot: The arm, for the forward kinematics of the bound.
        period_s: The controller period P [s] (0.002 e-Series, 0.008 CB3).
        program_name: URScript identifier of the program (see :func:`script_identifier`).
        servoj_t: servoj's t [s], a whole number of periods up to :data:`SERVOJ_T_MAX`
            (default: one period).
        lookahead_time: servoj lookahead time [s], in [0.03, 0.2] (default 0.1).
        gain: servoj proportional gain, in [100, 2000] (default 300).
        start_output: Standard digital output (0..7) set high at the first servoj, or None
            (no start signal).
        ready_input: Standard digital input to wait for before the start, or None (no wait).
        bound: The largest deviation of the script's targets from the rows.
        approach_speed, approach_acceleration: movej to the first row [rad/s, rad/s^2].
        keep: The program's bounds: the script's targets keep their clearance from joint 1's
            axis and their wrist and elbow bands too (:class:`~.decimate.Reference`); None:
            only the deviation bound.

    Raises:
        ValueError: the rows are not sampled at ``period_s``; a parameter is out of range;
            the name is not an identifier; a value is not finite.
        cobotplan.outputs.decimate.BoundNotMet: the bound cannot be met at this servoj t.
    """
    period = float(period_s)
    if not math.isfinite(period) or period <= 0.0:
        raise ValueError(f"period_s must be a positive number of seconds, got {period_s!r}")
    if not _IDENTIFIER.match(program_name or "") or program_name in RESERVED or program_name.startswith(PREFIX):
        raise ValueError(f"program name {program_name!r} is not a URScript identifier "
                         f"(letters, digits, '_', not a keyword); e.g. {script_identifier(program_name or '')!r}")
    steps = servo_steps(period if servoj_t is None else float(servoj_t), period)
    check_lookahead(lookahead_time)
    check_gain(gain)
    check_digital(start_output, "start_output")
    check_digital(ready_input, "ready_input")
    if not (approach_speed > 0 and approach_acceleration > 0):
        raise ValueError("approach_speed and approach_acceleration must be > 0")
    times = np.asarray(traj.times, dtype=float)
    joints = np.asarray(traj.joints, dtype=float)
    rates = np.asarray(velocities, dtype=float)
    n_cart = joints.shape[1] - len(traj.joint_names)
    if len(traj.joint_names) != 6:
        raise ValueError(f"URScript drives 6 arm joints, the trajectory has {len(traj.joint_names)}")
    if rates.shape != joints.shape:
        raise ValueError(f"velocities must have the rows' shape {joints.shape}, got {rates.shape}")
    if not (np.all(np.isfinite(joints)) and np.all(np.isfinite(times)) and np.all(np.isfinite(rates))):
        raise ValueError("the trajectory has non-finite values")
    u = _row_coordinates(times, period)

    q = np.round(joints[:, n_cart:], DECIMALS)
    v = np.round(rates[:, n_cart:], DECIMALS)

    def interpolant(a, b, rows):
        return hermite(u[a, None], u[b, None], q[a], q[b], v[a], v[b], u[rows, None], period)

    n = len(times)
    candidates = np.union1d(np.arange(0, n, steps), [n - 1])
    reference = Reference(robot, joints, n_cart, cart=False, keep=keep)
    if min(bound.flange, bound.joint) <= FLOAT32_MARGIN:
        raise ValueError(f"the bound must exceed {FLOAT32_MARGIN:g} (m, rad), kept for the controller's 32-bit "
                         f"arithmetic; got flange {bound.flange:g} m, joints {bound.joint:g} rad")
    search = Bound(bound.flange - FLOAT32_MARGIN, bound.joint - FLOAT32_MARGIN, bound.cart, FLOAT32_MARGIN)
    decimation = decimate(reference, interpolant, search, candidates, required=traj.waypoint_rows)
    rows = decimation.knots
    knots = ServoKnots(rows, u[rows], q[rows], v[rows], period)
    every = np.arange(n)
    controller = reference.measure(every, knots.targets(u, np.float32))
    assert controller is not None
    if not controller.within(bound):
        raise BoundNotMet(f"in 32-bit arithmetic the script's targets deviate by {controller.describe()}")
    calls = math.ceil(u[-1] / steps - 1e-9)
    text = _script(knots, steps, calls, times[-1], program_name, lookahead_time, gain, start_output,
                   ready_input, approach_speed, approach_acceleration, decimation)
    return URScriptExport(text, knots, decimation, controller, steps, calls)


def _script(knots: ServoKnots, steps: int, calls: int, end: float, name: str, lookahead_time: float,
            gain: float, start_output: int | None, ready_input: int | None, approach_speed: float,
            approach_acceleration: float, decimation: Decimation) -> str:
    period = knots.period
    servo_t = _number(steps * period)
    count = len(knots.rows)
    dev = decimation.deviation
    lines = [
        f"# cobotplan URScript export: {name}",
        f"# {count} knots; servoj every {servo_t} s ({steps} controller period(s) of {_number(period)} s), "
        f"{calls} calls, {_number(end)} s; arm joints in rad, speeds in rad/s.",
        "# Between knots the loop sends the cubic Hermite of the knots' positions and velocities; it stays within",
        f"# {dev.describe(SI)} of the planned rows (forward kinematics at every row).",
    ]
    if start_output is None:
        lines.append("# No start signal: start the cart drive at the first servoj by other means.")
    else:
        lines.append(f"# Start signal: standard digital output {start_output} rises at the first servoj (t = 0 of "
                     "the cart CSV).")
    lines += [
        f"def {name}():",
        f'  textmsg("cobotplan {name}: {count} knots, {calls} servoj steps of {servo_t} s, {_number(end)} s")',
    ]
    if start_output is not None:
        lines.append(f"  set_standard_digital_out({start_output}, False)")
    joint = ", ".join(f"qq[b + {j}] + (qq[b + {j + 6}] - qq[b + {j}]) * w1 + vv[b + {j}] * w2 + vv[b + {j + 6}] * w3"
                      .replace("b + 0]", "b]") for j in range(6))
    lines += [
        f"  def {HELPER}(r, kk, qq, vv, n):",
        "    i = 0",
        "    while r < kk[n - 1]:",
        f"      r = r + {steps}.0",
        "      while i < n - 2 and r > kk[i + 1]:",
        "        i = i + 1",
        "      end",
        "      u0 = kk[i]",
        "      d = kk[i + 1] - u0",
        "      s = (r - u0) / d",
        "      if s > 1.0:",
        "        s = 1.0",
        "      end",
        f"      h = d * {_number(period)}",
        "      w1 = s * s * (3.0 - 2.0 * s)",
        "      w2 = s * (1.0 - s) * (1.0 - s) * h",
        "      w3 = s * s * (s - 1.0) * h",
        "      b = 6 * i",
        f"      servoj([{joint}], t={servo_t}, lookahead_time={_number(lookahead_time)}, gain={_gain(gain)})",
        "    end",
        "    return r",
        "  end",
    ]
    chunks = []
    for c, first in enumerate(range(0, count - 1, KNOTS_PER_LIST - 1)):
        sl = slice(first, min(first + KNOTS_PER_LIST, count))
        size = sl.stop - sl.start
        chunks.append((c, size))
        lines.append(f"  {PREFIX}k{c} = [" + ", ".join(_number(x) for x in knots.u[sl]) + "]")
        lines.append(f"  {PREFIX}q{c} = [" + ", ".join(_fixed(knots.positions[sl].reshape(-1))) + "]")
        lines.append(f"  {PREFIX}v{c} = [" + ", ".join(_fixed(knots.velocities[sl].reshape(-1))) + "]")
    first_q = "[" + ", ".join(_fixed(knots.positions[0])) + "]"
    lines.append(f"  movej({first_q}, a={_number(approach_acceleration)}, v={_number(approach_speed)})")
    if ready_input is not None:
        lines += [
            f'  textmsg("cobotplan {name}: waiting for the cart (standard digital input {ready_input})")',
            f"  while not get_standard_digital_in({ready_input}):",
            "    sync()",
            "  end",
        ]
    if start_output is not None:
        lines.append(f"  set_standard_digital_out({start_output}, True)")
    lines.append("  r = 0.0")
    lines.extend(f"  r = {HELPER}(r, {PREFIX}k{c}, {PREFIX}q{c}, {PREFIX}v{c}, {size})" for c, size in chunks)
    if start_output is not None:
        lines.append(f"  set_standard_digital_out({start_output}, False)")
    lines += [
        f'  textmsg("cobotplan {name}: done")',
        "end",
        f"{name}()",
    ]
    return "\n".join(lines) + "\n"


def cart_csv_text(traj: Trajectory, delay_s: float = 0.0) -> str:
    """The cart's rows for its own drive, every row, at t + ``delay_s`` [s]: ``t,cart`` [s, m] on a
    rail, ``t,cart_x,cart_y`` [s, m, m] with two cart axes (the columns of ``traj.cart_names``).

    A positive delay makes the cart's row for t due that long after the start signal
    (to match servoj's lag of about its lookahead time); 0 keeps the trajectory's times.
    Numbers are written as in the trajectory CSV (:data:`~cobotplan.outputs.csv.NUMBER`).
    """
    check_cart_delay(delay_s)
    times = np.asarray(traj.times, dtype=float) + float(delay_s)
    cart = np.asarray(traj.joints)[:, :traj.axes]
    return ",".join(["t", *traj.cart_names]) + "\n" + format_timed(times, cart)
