"""The paper's variational cart law: minimise the discretised functional (7)/(10).

F(x) = Δt Σ_i H_i(x_i) + (α / Δt) Σ_i (x_{i+1} - x_i)²

is eq. (10) with the time scaling of the continuous functional (7) kept (the
Riemann sums of ∫H dt and α∫ẋ² dt), so α means the same for any step. H_i is
the tent density of Fig. 4: 0 at the boundary of the forbidden interval, 1 at
its centre. The ends are fixed to the taught q0 (8); the rail bounds every
sample. Minimised by L-BFGS-B with the analytic gradient.

**Two axes** (``cart.axes: [x, y]``, :func:`planar_solve`). The carriage c_i = (x_i, y_i)
[m] at each sample; the flange seen from joint 1's axis is ρ_i = centre_i - c_i (centre_i:
the flange's xy less the axis's with the carriage at (0, 0)). The functional is

    F(c) = Δt Σ_i H(ρ_i) + (α / Δt) Σ_i |c_{i+1} - c_i|²,

with H the radial tent H(ρ) = max(0, 1 - |ρ| / R), R = r_C + margin + :data:`DENSITY_PAD`
(1 at the flange's xy, 0 on the circle of radius R: the 2-D analogue of Fig. 4; across the
disk along x it is a cone, not the one-axis tent, whose slope is 1 / half-chord). Every
sample stays in the box of axis travel, the ends are the taught (x, y), and L-BFGS-B
minimises F with its analytic gradient (dH/dc = ρ / (|ρ| R) inside the disk, 0 outside and,
a subgradient, at ρ = 0). Initial guesses (:func:`planar_initial_guess`):

* ``linear``: both axes linear in time (the paper's);
* ``admissible``: the corridor's planar law (:mod:`.planar`) at the samples, admissible and in
  the homotopy class the taught joint 1 asks for, then pulled taut in that class as the one-axis
  guess is (§3.1 carried out): with H's disk taken as a hard constraint, F reduces to its
  regulariser, whose minimiser outside the disks (a taut string) is found by tangent
  half-planes u_i·ρ_i >= R at the current iterate, u_i = ρ_i / |ρ_i|, one banded QP each
  (:mod:`.qp`), iterated to a fixed point (every half-plane keeps ρ_i within 90° of the
  iterate's, so the class never changes). L-BFGS-B alone does not get there from the planar
  law: F is not smooth on the circle where the optimum lies, and on the paper's segment (5,068
  samples) it stops after 2,900 iterations with F 22 % above the taut string's. The planar law
  itself when the tautening fails, the linear law for a segment the planar law has no law for;
* ``rail``: the one-axis guess sends the cart to the rail's end on its side of the flange. On two
  axes "the end on its side" is taken along the admissible guess's direction: at every sample
  where the density's disk meets the box, the carriage moves away from the flange along the ray
  from the flange through the admissible guess until the box's edge, elsewhere it is the
  admissible guess. The flange's azimuth from the axis is the admissible guess's at every
  sample (so the same class), and the guess is admissible by construction wherever that one
  is. With a narrow y travel the edge is mostly the y limit, not the rail's end: the guess is
  then close to the admissible one, not to the one-axis rail guess.

The sides are not chosen here (there are no blobs in 2-D): a guess's class is the class of the
result, and the rows' measurement judges it (``linear`` may end in another one).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from ..findings import Finding, Reason
from ..motion import SegmentMotion
from .branches import choose_sides, reference_law
from .problem import CartLaw, CartProblem, Guess, SegmentLaw, SegmentProblem, segment_by_segment
from .region import BELOW, Blob, Region, region

#: Extra radius [m] the density covers beyond r_C + margin, so that the soft optimum,
#: which settles on the density's boundary, is strictly outside the cylinder.
DENSITY_PAD = 1e-3
#: L-BFGS-B's settings (scipy.optimize.minimize's options): corrections kept, the relative
#: reduction of F and the projected gradient that end it, and its cap on evaluations of F.
LBFGSB_MAXCOR = 20
LBFGSB_FTOL = 1e-15
LBFGSB_GTOL = 1e-12
LBFGSB_MAXFUN = 15000
#: L-BFGS-B's line-search steps per iteration (scipy's default).
LBFGSB_MAXLS = 20
#: The signature of the compiled L-BFGS-B routine that :func:`minimize_lbfgsb` drives.
_SETULB = "setulb(m,x,l,u,nbd,f,g,factr,pgtol,wa,iwa,task,lsave,isave,dsave,maxls,ln_task)"
#: Its task codes (scipy.optimize._lbfgsb_py), and the words of its messages.
_FG, _NEW_X, _CONVERGENCE, _STOP = 3, 1, 4, 5
_STATUS = {0: "START", 1: "NEW_X", 2: "RESTART", 3: "FG", 4: "CONVERGENCE", 5: "STOP", 6: "WARNING",
           7: "ERROR", 8: "ABNORMAL"}
_TASK = {401: "NORM OF PROJECTED GRADIENT <= PGTOL", 402: "RELATIVE REDUCTION OF F <= FACTR*EPSMCH",
         501: "CPU EXCEEDING THE TIME LIMIT", 502: "TOTAL NO. OF F,G EVALUATIONS EXCEEDS LIMIT",
         503: "PROJECTED GRADIENT IS SUFFICIENTLY SMALL", 504: "TOTAL NO. OF ITERATIONS REACHED LIMIT",
         505: "CALLBACK REQUESTED HALT", 601: "ROUNDING ERRORS PREVENT PROGRESS", 602: "STP = STPMAX",
         603: "STP = STPMIN", 604: "XTOL TEST SATISFIED"}


@cache
def _setulb():
    """scipy's compiled L-BFGS-B routine, loaded on its own (None: not laid out as expected).

    ``scipy.optimize`` costs about 0.3 s to import (linprog, scipy.fft and scipy.special come
    with it) for this one routine, half of ``cobotplan compare``; its compiled module is loaded
    alone (:func:`cobotplan.linalg.scipy_compiled`), in a few milliseconds. Should scipy lay its
    files out otherwise or change the routine's signature, :func:`minimize_lbfgsb` calls
    ``scipy.optimize.minimize`` instead.
    """
    from ..linalg import scipy_compiled

    setulb = getattr(scipy_compiled("optimize", "_lbfgsb"), "setulb", None)
    doc = (getattr(setulb, "__doc__", None) or "").replace(" ", "")
    return setulb if doc.startswith(_SETULB) else None


def minimize_lbfgsb(objective, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_iterations: int,
                    callback=None) -> tuple[np.ndarray, int, bool, str]:
    """L-BFGS-B from ``x0`` within the bounds ``lower`` <= x <= ``upper`` (finite, per unknown).

    What ``scipy.optimize.minimize(objective, x0, jac=True, method="L-BFGS-B", ...)`` does with
    the options :data:`LBFGSB_MAXCOR`, :data:`LBFGSB_FTOL`, :data:`LBFGSB_GTOL` and
    ``maxiter=max_iterations``, iterate for iterate, on scipy's own compiled routine, without
    importing ``scipy.optimize`` (see :func:`_setulb`; it is imported when that routine is not found).

    Args:
        objective: ``objective(x) -> (F, dF/dx)``.
        callback: Called with a copy of each iterate.

    Returns:
        (x, iterations, converged, solver message).
    """
    x0 = np.asarray(x0, dtype=float).ravel()
    lower = np.broadcast_to(np.asarray(lower, dtype=float), x0.shape)
    upper = np.broadcast_to(np.asarray(upper, dtype=float), x0.shape)
    options = {"maxiter": max_iterations, "maxcor": LBFGSB_MAXCOR, "ftol": LBFGSB_FTOL, "gtol": LBFGSB_GTOL,
               "maxfun": LBFGSB_MAXFUN, "maxls": LBFGSB_MAXLS}
    setulb = _setulb()
    if setulb is None:
        from scipy.optimize import minimize

        result = minimize(objective, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lower, upper)),
                          callback=callback, options=options)
        return result.x, int(result.nit), bool(result.success), str(result.message)
    n, m = x0.size, LBFGSB_MAXCOR
    x = np.clip(x0, lower, upper)
    low, high = np.array(lower), np.array(upper)
    nbd = np.full(n, 2, dtype=np.int32)  # 2: bounded below and above
    f: np.ndarray | float = np.array(0.0)
    g = np.zeros(n)
    wa = np.zeros(2 * m * n + 5 * n + 11 * m * m + 8 * m)
    iwa = np.zeros(3 * n, dtype=np.int32)
    task, ln_task = np.zeros(2, dtype=np.int32), np.zeros(2, dtype=np.int32)
    lsave, isave, dsave = np.zeros(4, dtype=np.int32), np.zeros(44, dtype=np.int32), np.zeros(29)
    factr = LBFGSB_FTOL / np.finfo(float).eps
    evaluated, evaluations, iterations = None, 0, 0
    while True:
        setulb(m, x, low, high, nbd, f, g, factr, LBFGSB_GTOL, wa, iwa, task, lsave, isave, dsave, LBFGSB_MAXLS,
               ln_task)
        if task[0] == _FG:  # F and its gradient at x
            if evaluated is None or not np.array_equal(x, evaluated):
                value, grad = objective(x.copy())
                f, g = float(value), np.array(grad, dtype=float).ravel()
                evaluated, evaluations = x.copy(), evaluations + 1
        elif task[0] == _NEW_X:
            iterations += 1
            if callback is not None:
                callback(x.copy())
            if iterations >= max_iterations:
                task[0], task[1] = _STOP, 504
            elif evaluations > LBFGSB_MAXFUN:
                task[0], task[1] = _STOP, 502
        else:
            break
    converged = int(task[0]) == _CONVERGENCE
    message = f"{_STATUS.get(int(task[0]), str(int(task[0])))}: {_TASK.get(int(task[1]), '')}"
    return x, iterations, converged, message



def tent_density(x: np.ndarray, reg: Region) -> tuple[np.ndarray, np.ndarray]:
    """H(x) per sample (Fig. 4) and dH/dx [1/m]; zero where the region is absent."""
    center = 0.5 * (reg.lower + reg.upper)
    half = 0.5 * (reg.upper - reg.lower)
    with np.errstate(invalid="ignore", divide="ignore"):
        depth = 1.0 - np.abs(x - center) / half
        inside = depth > 0.0
        h = np.where(inside, depth, 0.0)
        dh = np.where(inside, -np.sign(x - center) / half, 0.0)
    return h, dh


def functional(x: np.ndarray, reg: Region, alpha: float, dt: float) -> tuple[float, np.ndarray]:
    """F and dF/dx for the full sample vector ``x`` [m] (eq. 10, time-scaled)."""
    h, dh = tent_density(x, reg)
    dx = np.diff(x)
    value = dt * float(h.sum()) + alpha / dt * float(dx @ dx)
    grad = dt * dh
    grad[:-1] -= 2.0 * alpha / dt * dx
    grad[1:] += 2.0 * alpha / dt * dx
    return value, grad


def setup(problem: SegmentProblem) -> tuple[Region, np.ndarray] | Finding:
    """The density's region and the initial guess of ``problem``, as the planner uses them.

    The sides are those the taught joints require (the variational law starts on them);
    the density covers r_C + margin + :data:`DENSITY_PAD`. A ``winding`` finding when no
    side choice gives the taught turn.
    """
    motion, rail = problem.motion, problem.rail
    reg = problem.region
    blobs = reg.blobs(problem.cart_start, problem.cart_end)
    choice = choose_sides(problem.robot, motion, reg, blobs, rail)
    if not choice.found:
        return Finding(motion.index, Reason.WINDING, f"{Reason.WINDING}: {choice.detail}", None, choice.reachable)
    density = region(motion, problem.robot.axis_xy, reg.radius + DENSITY_PAD)
    start = initial_guess(problem.guess, density, density.blobs(problem.cart_start, problem.cart_end),
                          choice.sides, problem.cart_start, problem.cart_end, rail)
    return density, start


def segment_law(problem: SegmentProblem):
    """Minimise the functional from the problem's initial guess, on the sides the taught joints require."""
    ready = setup(problem)
    if isinstance(ready, Finding):
        return ready
    density, start = ready
    law, iterations, converged, note = variational_law(problem.motion, density, start, problem.alpha, problem.rail)
    return law, iterations, converged, note


def solve(problem: CartProblem) -> CartLaw:
    """The variational law of every segment: on one axis eq. (10) in x, on two :func:`planar_solve`."""
    if problem.axes > 1:
        return planar_solve(problem)
    return segment_by_segment(problem, "variational", segment_law)


def initial_guess(kind: str, reg: Region, blobs: list[Blob], sides: tuple[int, ...],
                  cart_start: float, cart_end: float, rail: tuple[float, float]) -> np.ndarray:
    """``linear`` (the paper's), ``admissible`` or ``rail`` (§3.1 / Fig. 9: the cart steps
    to the rail's end on the chosen side of each blob, and back).

    ``admissible`` is §3.1's strategy carried out: with H's region taken as a hard
    constraint on the chosen side of each blob, F reduces to its regulariser, whose
    minimiser in that corridor (the shortest path: a taut string, solved exactly as a
    tridiagonal QP) is continuous, admissible by construction and, whenever H's slope
    exceeds the constraint's multiplier (exact penalty), already a minimiser of F itself.
    """
    n = len(reg.times)
    kind = Guess(kind).value
    if kind == "linear":
        return np.linspace(cart_start, cart_end, n)
    if kind == "admissible":
        pushed = reference_law(reg, blobs, cart_start, cart_end, sides, pad=2 * DENSITY_PAD)
        return _taut_string(reg, blobs, sides, cart_start, cart_end, rail, pushed)
    if kind == "rail":
        x = np.linspace(cart_start, cart_end, n)
        for blob, side in zip(blobs, sides):
            x[blob.first:blob.last + 1] = rail[0] if side == BELOW else rail[1]
        x[0], x[-1] = cart_start, cart_end
        return x
    raise ValueError(f"unknown initial guess '{kind}'")


def _taut_string(reg: Region, blobs: list[Blob], sides: tuple[int, ...], cart_start: float,
                 cart_end: float, rail: tuple[float, float], start: np.ndarray) -> np.ndarray:
    """Minimiser of Σ(Δx)² with x outside H's region on the chosen sides, inside the rail."""
    from .branches import corridor_bounds
    from .qp import BandedQP
    from .qp import solve as solve_qp

    lo, hi = corridor_bounds(reg, blobs, sides, rail)  # H's support is the region itself
    n = len(reg.times)
    fixed = np.array([0, n - 1])
    x_fixed = np.zeros(n)
    x_fixed[0], x_fixed[-1] = cart_start, cart_end
    scale = (n - 1) / max(abs(cart_end - cart_start), 1e-2) ** 2
    if np.any(lo[1:-1] >= hi[1:-1]):
        return start
    result = solve_qp(BandedQP.differences(scale, 0.0, lo, hi, None, None, fixed, x_fixed), np.clip(start, lo, hi),
                      tol=1e-7)
    x = result.x
    if not (np.all(np.isfinite(x)) and result.max_violation <= 1e-9):
        return start
    return x


def variational_law(motion: SegmentMotion, reg: Region, guess: np.ndarray, alpha: float,
                    rail: tuple[float, float], max_iterations: int = 20000,
                    callback=None) -> tuple[SegmentLaw, int, bool, str]:
    """Minimise the functional from ``guess`` (a full sample vector, ends = taught q0).

    Returns:
        The law, L-BFGS-B's iterations, whether it converged, and its message.

    Args:
        reg: Region for the density, radius r_C + margin + DENSITY_PAD.
        callback: Called with each iterate (full vector) — for plots of the iterates.
    """
    dt = motion.dt
    x = np.array(guess, dtype=float)
    x0, x1 = float(motion.q_start[0]), float(motion.q_end[0])
    x[0], x[-1] = x0, x1

    def objective(inner: np.ndarray) -> tuple[float, np.ndarray]:
        full = np.concatenate(([x0], inner, [x1]))
        value, grad = functional(full, reg, alpha, dt)
        return value, grad[1:-1]

    inner0 = np.clip(x[1:-1], rail[0], rail[1])
    cb = None if callback is None else (lambda xk: callback(np.concatenate(([x0], xk, [x1]))))
    if inner0.size == 0:
        return SegmentLaw(motion, x), 0, True, "no interior samples"
    inner, iterations, converged, message = minimize_lbfgsb(objective, inner0, np.full(inner0.size, rail[0]),
                                                            np.full(inner0.size, rail[1]), max_iterations, cb)
    law = np.concatenate(([x0], inner, [x1]))
    return SegmentLaw(motion, law), iterations, converged, message


# -- two axes -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PlanarDensity:
    """The radial tent H of the two-axis functional at a segment's samples.

    Attributes:
        centre: The flange's xy less joint 1's axis's with the carriage at (0, 0), per sample
            (n + 1, 2) [m]: ρ = centre - c for carriage position c.
        radius: R [m]: H is 1 at ρ = 0 and 0 from |ρ| = R on.
    """

    centre: np.ndarray
    radius: float

    def values(self, cart: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """H per sample (n + 1,) and dH/dc (n + 1, 2) [1/m] for carriage positions ``cart`` (n + 1, 2) [m]."""
        rho = self.centre - np.asarray(cart, dtype=float)
        dist = np.hypot(rho[:, 0], rho[:, 1])
        inside = dist < self.radius
        h = np.where(inside, 1.0 - dist / self.radius, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            dh = np.where((inside & (dist > 0.0))[:, None], rho / (dist * self.radius)[:, None], 0.0)
        return h, dh


def planar_density(motion: SegmentMotion, axis_xy: np.ndarray, radius: float) -> PlanarDensity:
    """The density of ``motion``'s samples for r_C + margin = ``radius`` [m] (R = radius + DENSITY_PAD)."""
    centre = motion.positions[:, :2] - np.asarray(axis_xy, dtype=float)
    return PlanarDensity(centre, float(radius) + DENSITY_PAD)


def planar_functional(cart: np.ndarray, density: PlanarDensity, alpha: float,
                      dt: float) -> tuple[float, np.ndarray]:
    """F and dF/dc (n + 1, 2) for the carriage at every sample ``cart`` (n + 1, 2) [m] (the two-axis eq. 10)."""
    cart = np.asarray(cart, dtype=float)
    h, dh = density.values(cart)
    step = np.diff(cart, axis=0)
    value = dt * float(h.sum()) + alpha / dt * float(np.sum(step * step))
    grad = dt * dh
    grad[:-1] -= 2.0 * alpha / dt * step
    grad[1:] += 2.0 * alpha / dt * step
    return value, grad


def planar_solve(problem: CartProblem) -> CartLaw:
    """The two-axis variational law, segment by segment, from the problem's initial guess.

    The corridor's planar law (for the ``admissible`` and ``rail`` guesses) is planned once for
    the whole program, when the first segment needs it.
    """
    guess = Guess(problem.guess)
    planned: list[tuple[SegmentLaw | Finding, ...]] = []

    def admissible(j: int) -> SegmentLaw | Finding | None:
        if guess == Guess.LINEAR:
            return None
        if not planned:
            from . import planar

            planned.append(planar.solve(problem).segments)
        return planned[0][j]

    def law(segment: SegmentProblem):
        j = next(k for k, m in enumerate(problem.motions) if m is segment.motion)
        density, start = planar_setup(problem, j, admissible(j))
        return planar_variational_law(segment.motion, density, start, problem.alpha, problem.travel)

    return segment_by_segment(problem, "variational", law)


def planar_setup(problem: CartProblem, j: int,
                 admissible: SegmentLaw | Finding | None = None) -> tuple[PlanarDensity, np.ndarray]:
    """The density and the initial guess (n + 1, 2) [m] of segment ``j`` (0-based) of a two-axis problem.

    Args:
        admissible: The corridor's planar law of that segment (or the finding why it has none), for
            the ``admissible`` and ``rail`` guesses; None: plan it here.
    """
    motion = problem.motions[j]
    density = planar_density(motion, problem.robot.axis_xy, problem.clearance)
    if admissible is None and Guess(problem.guess) != Guess.LINEAR:
        from . import planar

        admissible = planar.solve(problem).segments[j]
    positions = admissible.positions if isinstance(admissible, SegmentLaw) else None
    return density, planar_initial_guess(problem.guess, motion, density, problem.travel, positions)


def planar_initial_guess(kind: str, motion: SegmentMotion, density: PlanarDensity,
                         travel: tuple[tuple[float, float], ...], admissible: np.ndarray | None = None) -> np.ndarray:
    """The carriage (n + 1, 2) [m] at the samples from which the two-axis law starts (module docstring).

    Args:
        kind: ``linear``, ``admissible`` or ``rail``.
        admissible: The corridor's planar law at the samples (n + 1, 2), or None (then ``admissible``
            is the linear law, and ``rail`` starts from it).
    """
    kind = Guess(kind).value
    linear = motion.linear_cart(motion.times)
    linear[0], linear[-1] = motion.cart_start, motion.cart_end
    if kind == "linear":
        return linear
    ok = admissible is not None and np.shape(admissible) == linear.shape and np.all(np.isfinite(admissible))
    start = _planar_taut_string(motion, density, np.array(admissible, dtype=float), travel) if ok else linear
    if kind == "admissible":
        return start
    if kind == "rail":
        from .winding import ray_box

        lo = np.array([a for a, _ in travel], dtype=float)
        hi = np.array([b for _, b in travel], dtype=float)
        centre = density.centre
        away = start - centre  # from the flange (in carriage coordinates) to the carriage
        dist = np.hypot(away[:, 0], away[:, 1])
        gap = np.linalg.norm(np.maximum(np.maximum(lo - centre, centre - hi), 0.0), axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = away / dist[:, None]
        entry, exit_ = ray_box(lo - centre, hi - centre, np.where(dist[:, None] > 0.0, u, 1.0)[:, None, :])
        entry, exit_ = entry[:, 0], exit_[:, 0]
        move = (gap < density.radius) & (dist > 0.0) & (exit_ >= dist) & (entry <= exit_)
        x = start.copy()
        x[move] = np.clip(centre[move] + exit_[move, None] * u[move], lo, hi)
        x[0], x[-1] = motion.cart_start, motion.cart_end
        return x
    raise ValueError(f"unknown initial guess '{kind}'")


#: The taut string's fixed point: the largest move [m] of a sample between two of its convex
#: programs that ends the iteration, and the most programs.
TAUT_TOLERANCE = 1e-7
TAUT_ITERATIONS = 30


def _planar_taut_string(motion: SegmentMotion, density: PlanarDensity, start: np.ndarray,
                        travel: tuple[tuple[float, float], ...]) -> np.ndarray:
    """The minimiser of Σ|Δc|² with every interior sample outside H's disk in ``start``'s class and
    inside the box, from ``start`` (n + 1, 2) [m] (module docstring); ``start`` when a program fails."""
    from .qp import BandedQP, Rows
    from .qp import solve as solve_qp

    n1 = len(start)
    if n1 <= 2:
        return start
    size = 2 * n1  # unknowns interleaved per sample: x_0, y_0, x_1, y_1, ...
    lo = np.tile([a for a, _ in travel], n1).astype(float)
    hi = np.tile([b for _, b in travel], n1).astype(float)
    chord = float(np.linalg.norm(start[-1] - start[0]))
    weight = (n1 - 1) / max(chord, 1e-2) ** 2  # keeps the objective's gradients of order one
    hessian = np.zeros((3, size))  # upper band storage: hessian[kd - d, j] = H[j - d, j]
    hessian[2] = 2.0 * weight
    hessian[2, [0, 1, -2, -1]] = weight
    hessian[0, 2:] = -weight  # c_i and c_(i+1), same axis: two unknowns apart
    fixed = np.array([0, 1, size - 2, size - 1])
    z_fixed = np.zeros(size)
    z_fixed[:2], z_fixed[-2:] = motion.cart_start, motion.cart_end
    centre = density.centre[1:-1]
    box = Rows.bounds(lo, hi)
    cart = np.clip(start, lo[:2], hi[:2])
    cart[0], cart[-1] = motion.cart_start, motion.cart_end
    best = None
    for _ in range(TAUT_ITERATIONS):
        rho = centre - cart[1:-1]
        dist = np.hypot(rho[:, 0], rho[:, 1])
        if not np.all(dist > 0.0):
            break
        u = rho / dist[:, None]
        # u_i·(centre_i - c_i) >= R  <=>  u_i·c_i <= u_i·centre_i - R
        disk = Rows(2 * np.arange(1, n1 - 1), u, np.full(n1 - 2, -np.inf),
                    np.einsum("ij,ij->i", u, centre) - density.radius)
        result = solve_qp(BandedQP(hessian, (box, disk), fixed, z_fixed), cart.ravel(), tol=1e-7)
        if not (np.all(np.isfinite(result.x)) and result.max_violation <= 1e-9):
            break
        new = result.x.reshape(n1, 2)
        new[0], new[-1] = motion.cart_start, motion.cart_end
        move = float(np.max(np.abs(new - cart)))
        cart = best = new
        if move < TAUT_TOLERANCE:
            break
    return start if best is None else best


def planar_variational_law(motion: SegmentMotion, density: PlanarDensity, guess: np.ndarray, alpha: float,
                           travel: tuple[tuple[float, float], ...], max_iterations: int = 20000,
                           callback=None) -> tuple[SegmentLaw, int, bool, str]:
    """L-BFGS-B on the two-axis functional from ``guess`` (n + 1, 2) [m], ends fixed to the taught
    (x, y), every sample inside the box of ``travel`` (per axis (lower, upper) [m]).

    Returns:
        (law with positions (n + 1, 2), iterations, converged, solver message). ``callback(c)``
        receives each iterate (n + 1, 2).
    """
    dt = motion.dt
    start, end = np.asarray(motion.cart_start, dtype=float), np.asarray(motion.cart_end, dtype=float)
    x = np.array(guess, dtype=float)
    x[0], x[-1] = start, end
    if len(x) <= 2:
        return SegmentLaw(motion, x), 0, True, "no interior samples"
    lo = np.array([a for a, _ in travel], dtype=float)
    hi = np.array([b for _, b in travel], dtype=float)

    def full(inner: np.ndarray) -> np.ndarray:
        return np.vstack((start, inner.reshape(-1, 2), end))

    def objective(inner: np.ndarray) -> tuple[float, np.ndarray]:
        value, grad = planar_functional(full(inner), density, alpha, dt)
        return value, grad[1:-1].ravel()

    inner0 = np.clip(x[1:-1], lo, hi).ravel()
    cb = None if callback is None else (lambda xk: callback(full(xk)))
    inner, iterations, converged, message = minimize_lbfgsb(objective, inner0, np.tile(lo, len(x) - 2),
                                                            np.tile(hi, len(x) - 2), max_iterations, cb)
    return SegmentLaw(motion, full(inner)), iterations, converged, message
