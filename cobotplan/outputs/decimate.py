"""Knots for a controller that interpolates: a subset of dense rows with a verified bound.

A controller given knots interpolates between them in its own way. :func:`decimate`
picks a subset of the rows of a dense trajectory (rows at the controller period, see
the plan at a rate) such that the *consumer's* interpolation between
the chosen knots stays within a :class:`Bound` of every dense row:

- the flange, by forward kinematics of the arm joints, within ``Bound.flange`` [m]
  (a distance in the carriage frame: the same for any cart position, on one axis or two);
- every arm joint within ``Bound.joint`` [rad];
- every cart column (``cart``, or ``cart_x`` and ``cart_y``) within ``Bound.cart`` [m],
  each axis on its own, when the consumer drives the cart.

The carriage only translates the arm, so the flange's world position is its carriage-frame
position plus the cart's values (x, or x and y): where the consumer replays the cart
exactly (the URScript export's cart CSV holds every row) the world error is the
carriage-frame error; where it interpolates the cart too (ROS 2) the world error is at most
``Bound.flange`` plus the cart's error, ``Bound.cart`` per axis.

With ``keep`` (the program's :class:`~cobotplan.verify.Bounds`), the consumer's rows must also
stay as clear of the singularities as the plan's: the flange at least r_C + margin from
joint 1's axis, and |sin q5|, |sin q3| at least the sines of the wrist and elbow bands (where
a dense row itself keeps less, as a refused plan's may, no less than that row). A bound of
0.1 mm is far more than the clearance a plan may leave, so without it the interpolation could
enter the cylinder the plan keeps clear of.

The interpolation is a parameter (an :data:`Interpolant`): the URScript loop's cubic
Hermite (:mod:`.urscript`), joint_trajectory_controller's quintic (:mod:`.ros2`). Its
value between two knots may depend only on the data at those two knots, so a segment
can be measured on its own.

The search is greedy: from each knot the farthest next knot is found by galloping
(1, 2, 4, ... candidates ahead, until a segment breaks the bound) and then bisection.
A segment is measured on every dense row it spans, knots included (the knot data may
be rounded), the joints first and forward kinematics only when the joints pass. A
measurement costs the segment's length L, so a knot costs O(L log L) and the whole
search O(N log N) for N rows. The greedy count is the least possible whenever every
part of a segment that meets the bound meets it too (as for smooth rows). The chosen
knots are then measured again on every dense row (:func:`deviation`): the result is
verified, not assumed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..program.units import Units, shown
from ..robot import Robot
from ..verify import Bounds

#: Default bound: flange [m], arm joints [rad], cart [m].
FLANGE_TOLERANCE = 1e-4
JOINT_TOLERANCE = 1e-3
CART_TOLERANCE = 1e-4

#: A long segment is first measured on every PREVIEW_STRIDE-th row: most that break the
#: bound are refused there, at a fraction of the cost.
PREVIEW_STRIDE = 16

#: ``interpolant(a, b, rows)``: the consumer's rows at dense row indices ``rows`` on the
#: segments from knot row ``a`` to knot row ``b`` (arrays of the same shape, or scalars).
#: It returns (len(rows), columns): the cart columns then the 6 arm joints, or only the
#: arm joints when the cart is not driven by the consumer.
Interpolant = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class BoundNotMet(ValueError):
    """The bound cannot be met (even adjacent candidate knots break it)."""


@dataclass(frozen=True)
class Bound:
    """Largest deviation allowed from the dense rows.

    Attributes:
        flange: Flange position [m], by forward kinematics of the arm joints.
        joint: Any arm joint [rad].
        cart: Any cart column [m], each axis on its own.
        keep_margin: With a reference that keeps the singularities, how much more than it
            the search keeps [m for the clearance; the bands' sines take it as a number]
            (e.g. for a consumer's 32-bit arithmetic).
    """

    flange: float = FLANGE_TOLERANCE
    joint: float = JOINT_TOLERANCE
    cart: float = CART_TOLERANCE
    keep_margin: float = 0.0


#: The default bound.
DEFAULT_BOUND = Bound()


@dataclass(frozen=True)
class Deviation:
    """Worst deviation of an interpolation from the dense rows.

    Attributes:
        flange: Largest flange distance [m] and the dense row where it occurs.
        joint: Largest arm joint deviation [rad] and its row.
        cart: Largest cart deviation [m] over the cart's axes and its row; None when the cart is not checked.
        clearance: Least distance of the interpolated flange from joint 1's axis [m] and its
            row; None when the singularities are not kept (no ``keep``).
        unkept_row: The first row where the interpolation comes nearer a singularity than
            ``keep`` allows (clearance or a band), or -1 (none).
    """

    flange: float
    flange_row: int
    joint: float
    joint_row: int
    cart: float | None
    cart_row: int
    clearance: float | None = None
    clearance_row: int = -1
    unkept_row: int = -1

    def within(self, bound: Bound) -> bool:
        return (self.flange <= bound.flange and self.joint <= bound.joint
                and (self.cart is None or self.cart <= bound.cart) and self.unkept_row < 0)

    def describe(self, units: Units | None = None) -> str:
        """The deviations (the flange's and the cart's in mm, the joints' in ``units``' angle) and the
        clearance kept in ``units``' length; by default the units messages show values in
        (:func:`.program.units.shown`), SI in the files' own headers."""
        units = shown() if units is None else units
        text = f"flange {self.flange * 1000:.4f} mm, joints {units.number(self.joint, 'angle', '.2e')} {units.angle}"
        if self.cart is not None:
            text += f", cart {self.cart * 1000:.4f} mm"
        if self.clearance is not None:
            text += (f"; flange at least {units.number(self.clearance, 'length', '.6f')} {units.length} "
                     "from joint 1's axis")
        if self.unkept_row >= 0:
            text += f"; nearer a singularity than the plan keeps at row {self.unkept_row}"
        return text


@dataclass(frozen=True)
class Decimation:
    """Chosen knots and their verified deviation.

    Attributes:
        knots: Row indices into the dense rows, increasing, from 0 to the last row.
        deviation: Measured on every dense row with these knots.
    """

    knots: np.ndarray
    deviation: Deviation


class Reference:
    """The dense rows a consumer's interpolation is held against.

    Args:
        robot: The arm, for forward kinematics.
        joints: Dense rows (N, n_cart + 6): cart columns [m] then arm joints [rad].
        n_cart: Number of cart columns: the robot's cart axes (``robot.axes``, 1 or 2).
        cart: Whether the consumer drives the cart (its columns are then checked).
        keep: The program's bounds, whose clearance and bands the consumer's rows must keep
            too (module docstring); None: only the deviation is checked.

    Raises:
        ValueError: the rows' shape does not match, or ``n_cart`` is not the robot's axes.
    """

    def __init__(self, robot: Robot, joints: np.ndarray, n_cart: int, cart: bool, keep: Bounds | None = None):
        self.robot = robot
        self.joints = np.asarray(joints, dtype=float)
        self.n_cart = int(n_cart)
        self.cart = bool(cart)
        if self.joints.ndim != 2 or self.joints.shape[1] != self.n_cart + 6:
            raise ValueError(f"rows must have {self.n_cart} cart columns and 6 arm joints, got {self.joints.shape}")
        if self.n_cart != robot.axes:
            raise ValueError(f"the robot has {robot.axes} cart axes, the rows {self.n_cart} cart columns")
        self.arm = self.joints[:, self.n_cart:]
        self.flange = self.flange_of(self.arm)
        self.keep = keep
        if keep is not None:  # per kept quantity: what the program asks, and what each row keeps
            self.clearance_own = self.clearance_of(self.flange)
            self.bands = tuple((joint, math.sin(band), np.abs(np.sin(self.arm[:, joint])))
                               for band, joint in ((keep.wrist, 4), (keep.elbow, 2)) if band > 0)

    def __len__(self) -> int:
        return len(self.joints)

    def flange_of(self, arm: np.ndarray) -> np.ndarray:
        """Flange positions [m] (N, 3) of arm joint rows in the carriage frame (every cart axis at 0)."""
        rows = np.zeros((len(arm), self.n_cart + 6))
        rows[:, self.n_cart:] = arm
        return self.robot.flange_positions_world(rows)

    def clearance_of(self, flange: np.ndarray) -> np.ndarray:
        """Distance [m] of carriage-frame flange positions (N, 3) from joint 1's axis (which moves with the cart)."""
        return self.robot.clearance(flange, np.zeros((len(flange), self.n_cart)) if self.n_cart > 1
                                    else np.zeros(len(flange)))

    def measure(self, rows: np.ndarray, got: np.ndarray, bound: Bound | None = None) -> Deviation | None:
        """Deviation of interpolated rows ``got`` at dense ``rows``; with ``bound``, None as soon as it is broken."""
        arm = got[:, -6:]
        joint_err = np.abs(arm - self.arm[rows]).max(axis=1)
        j = int(np.argmax(joint_err))
        if bound is not None and joint_err[j] > bound.joint:
            return None
        cart_err, c = None, 0
        if self.cart:
            errs = np.abs(got[:, :self.n_cart] - self.joints[rows, :self.n_cart]).max(axis=1, initial=0.0)
            c = int(np.argmax(errs))
            cart_err = float(errs[c])
            if bound is not None and cart_err > bound.cart:
                return None
        flange = self.flange_of(arm)
        flange_err = np.linalg.norm(flange - self.flange[rows], axis=1)
        f = int(np.argmax(flange_err))
        if bound is not None and flange_err[f] > bound.flange:
            return None
        clearance, k, unkept = None, 0, -1
        if self.keep is not None:
            extra = 0.0 if bound is None else bound.keep_margin
            clear = self.clearance_of(flange)
            k = int(np.argmin(clear))
            clearance = float(clear[k])
            short = clear < _floor(self.keep.clearance, self.clearance_own[rows], extra)
            for joint, sine, own in self.bands:
                short |= np.abs(np.sin(arm[:, joint])) < _floor(sine, own[rows], extra)
            if short.any():
                if bound is not None:
                    return None
                unkept = int(rows[int(np.argmax(short))])
        return Deviation(float(flange_err[f]), int(rows[f]), float(joint_err[j]), int(rows[j]),
                         cart_err, int(rows[c]), clearance, int(rows[k]), unkept)


def _floor(required: float, own: np.ndarray, extra: float) -> np.ndarray:
    """The least value an interpolated row may take: what the program requires (``required``)
    plus the search's margin ``extra``, where the dense row keeps that much more (a row that
    keeps less gets its own value less the margin, but no less than ``required``); a row that
    keeps less than ``required`` (a refused plan's) is its own floor, less the margin. With
    ``extra`` 0: min(required, own)."""
    return np.where(own >= required, np.minimum(required + extra, np.maximum(required, own - extra)), own - extra)


def deviation(reference: Reference, interpolant: Interpolant, knot_rows: Sequence[int] | np.ndarray) -> Deviation:
    """Deviation of the interpolation through ``knot_rows`` from every dense row (chunks of rows)."""
    knots = np.asarray(knot_rows, dtype=int)
    n = len(reference)
    if len(knots) < 2 or knots[0] != 0 or knots[-1] != n - 1 or np.any(np.diff(knots) <= 0):
        raise ValueError("knots must increase from row 0 to the last row")
    worst: Deviation | None = None
    step = 20_000
    for start in range(0, n, step):
        rows = np.arange(start, min(n, start + step))
        k = np.clip(np.searchsorted(knots, rows, side="right") - 1, 0, len(knots) - 2)
        got = interpolant(knots[k], knots[k + 1], rows)
        part = reference.measure(rows, got)
        assert part is not None
        worst = part if worst is None else _worse(worst, part)
    assert worst is not None
    return worst


def _worse(a: Deviation, b: Deviation) -> Deviation:
    """The worse of two deviations of consecutive rows, ``a``'s before ``b``'s, quantity by quantity."""
    f = a if a.flange >= b.flange else b
    j = a if a.joint >= b.joint else b
    c = a if a.cart is None or (b.cart is not None and a.cart >= b.cart) else b
    k = a if a.clearance is None or (b.clearance is not None and a.clearance <= b.clearance) else b
    return Deviation(f.flange, f.flange_row, j.joint, j.joint_row, c.cart, c.cart_row, k.clearance,
                     k.clearance_row, a.unkept_row if a.unkept_row >= 0 else b.unkept_row)


def decimate(reference: Reference, interpolant: Interpolant, bound: Bound = DEFAULT_BOUND,
             candidates: Sequence[int] | np.ndarray | None = None,
             required: Sequence[int] | np.ndarray = ()) -> Decimation:
    """The fewest knots the greedy search finds for ``interpolant`` within ``bound`` (module docstring).

    Args:
        reference: The dense rows.
        interpolant: The consumer's interpolation.
        bound: The largest deviation allowed.
        candidates: Rows that may be knots (default: every row); they must include the
            first and the last row.
        required: Rows that must be knots (e.g. waypoint rows); those that are not
            candidates are ignored.

    Raises:
        BoundNotMet: two adjacent candidates already break the bound, or the chosen knots,
            measured again on every dense row, do not meet it.
    """
    n = len(reference)
    cand = np.arange(n) if candidates is None else np.unique(np.asarray(candidates, dtype=int))
    if len(cand) < 2 or cand[0] != 0 or cand[-1] != n - 1:
        raise ValueError("the candidate knots must include the first and the last row")
    stops = sorted({int(p) for p in np.flatnonzero(np.isin(cand, np.asarray(required, dtype=int))) if p > 0}
                   | {len(cand) - 1})

    def meets(a: int, b: int, rows: np.ndarray) -> bool:
        got = interpolant(np.full(len(rows), a), np.full(len(rows), b), rows)
        return reference.measure(rows, got, bound) is not None

    def ok(p: int, q: int) -> bool:
        a, b = int(cand[p]), int(cand[q])
        rows = np.arange(a, b + 1)
        if len(rows) > 4 * PREVIEW_STRIDE and not meets(a, b, rows[::PREVIEW_STRIDE]):
            return False  # a segment that fails on some of its rows fails
        return meets(a, b, rows)

    knots, p = [0], 0
    for stop in stops:
        while p < stop:
            if not ok(p, p + 1):
                kept = "" if reference.keep is None else " or comes nearer a singularity than the plan keeps"
                raise BoundNotMet(f"the interpolation between rows {cand[p]} and {cand[p + 1]} already breaks "
                                  f"the bound (flange {bound.flange * 1000:g} mm, joints {bound.joint:g} rad){kept}")
            good, bad, step = p + 1, None, 2
            while good < stop:  # gallop
                q = min(p + step, stop)
                if ok(p, q):
                    good, step = q, step * 2
                else:
                    bad = q
                    break
            if bad is not None:
                while bad - good > 1:  # bisect
                    mid = (good + bad) // 2
                    if ok(p, mid):
                        good = mid
                    else:
                        bad = mid
            p = good
            knots.append(int(cand[p]))
    chosen = np.array(knots, dtype=int)
    measured = deviation(reference, interpolant, chosen)
    if not measured.within(bound):  # every segment met it: only an inconsistent interpolant gets here
        raise BoundNotMet(f"the chosen knots deviate by {measured.describe()} on the dense rows")
    return Decimation(chosen, measured)
