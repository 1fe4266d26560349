"""The variational cart law (cobotplan.cart.variational): the tent density, the functional (eq. (10), time
scaled) and its gradient against finite differences, the initial guesses, and the law, on one axis and on two
(``cart.axes: [x, y]``: the radial density against the robot's own clearance, the planar functional's gradient,
the law never above its start, the admissible and rail guesses)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import PROGRAMS
from two_axes import two_axis_twin

from cobotplan.cart import variational
from cobotplan.cart.region import ABOVE, BELOW, region
from cobotplan.cart.variational import functional, initial_guess, tent_density, variational_law
from cobotplan.plan import prepare, problem_for
from cobotplan.program import load_program


def _synthetic_region(n=60, r=0.2):
    t = np.linspace(0.0, 1.0, n)
    x = 0.5 + 0.1 * t
    y = -0.4 + 0.8 * t
    return region(SimpleNamespace(positions=np.column_stack([x, y, np.zeros(n)]), times=t * 6.0),
                  np.zeros(2), r)


def test_tent_density_shape():
    reg = _synthetic_region()
    present = reg.present
    centre = 0.5 * (reg.lower + reg.upper)
    h, dh = tent_density(np.where(present, centre, 0.0), reg)
    assert np.allclose(h[present], 1.0) and np.all(h[~present] == 0.0)
    for edge in (reg.lower, reg.upper):
        h, _ = tent_density(np.where(present, edge, 0.0), reg)
        assert np.allclose(h, 0.0, atol=1e-12)
    # linear between: a quarter of the way in from an edge is 1/2
    quarter = reg.lower + 0.25 * (reg.upper - reg.lower)
    h, dh = tent_density(np.where(present, quarter, 0.0), reg)
    assert np.allclose(h[present], 0.5)
    half = 0.5 * (reg.upper - reg.lower)
    assert np.allclose(dh[present], 1.0 / half[present])  # rising toward the centre
    three_q = reg.lower + 0.75 * (reg.upper - reg.lower)
    h, dh = tent_density(np.where(present, three_q, 0.0), reg)
    assert np.allclose(h[present], 0.5) and np.allclose(dh[present], -1.0 / half[present])
    # outside: zero, with zero slope
    h, dh = tent_density(np.where(present, reg.upper + 0.01, 5.0), reg)
    assert np.all(h == 0.0) and np.all(dh == 0.0)


def test_functional_value_is_eq10_time_scaled():
    reg = _synthetic_region()
    rng = np.random.default_rng(13)
    x = rng.uniform(0.2, 0.9, len(reg.times))
    alpha, dt = 0.01, reg.times[1] - reg.times[0]
    value, _ = functional(x, reg, alpha, dt)
    h = np.zeros(len(x))
    for i in range(len(x)):
        if reg.present[i] and reg.lower[i] < x[i] < reg.upper[i]:
            c, half = 0.5 * (reg.lower[i] + reg.upper[i]), 0.5 * (reg.upper[i] - reg.lower[i])
            h[i] = 1.0 - abs(x[i] - c) / half
    want = dt * h.sum() + alpha * dt * np.sum((np.diff(x) / dt) ** 2)  # Riemann sums of (7)
    assert value == pytest.approx(want, rel=1e-12)


def test_functional_gradient_matches_finite_differences():
    reg = _synthetic_region()
    rng = np.random.default_rng(14)
    alpha, dt = 0.01, reg.times[1] - reg.times[0]
    centre = np.nan_to_num(0.5 * (reg.lower + reg.upper), nan=0.0)
    for _ in range(5):
        x = rng.uniform(0.2, 0.9, len(reg.times))
        # stay away from the kinks of the tent (edges and centre) so FD is exact-ish
        h_fd = 1e-7
        for i in range(len(x)):
            if reg.present[i]:
                for k in (reg.lower[i], reg.upper[i], centre[i]):
                    if abs(x[i] - k) < 1e-4:
                        x[i] += 3e-4
        _, grad = functional(x, reg, alpha, dt)
        fd = np.empty_like(x)
        for i in range(len(x)):
            e = np.zeros_like(x)
            e[i] = h_fd
            fd[i] = (functional(x + e, reg, alpha, dt)[0] - functional(x - e, reg, alpha, dt)[0]) / (2 * h_fd)
        assert np.allclose(grad, fd, rtol=1e-5, atol=1e-7)
        assert np.any(tent_density(x, reg)[0] > 0)  # the density term took part


def test_initial_guesses():
    reg = _synthetic_region()
    xs, xe = 0.1, 0.3
    blobs = reg.blobs(xs, xe)
    rail = (0.0, 1.2)
    lin = initial_guess("linear", reg, blobs, (BELOW,), xs, xe, rail)
    assert np.allclose(lin, np.linspace(xs, xe, len(reg.times)))
    for side in (BELOW, ABOVE):
        adm = initial_guess("admissible", reg, blobs, (side,), xs, xe, rail)
        assert adm[0] == xs and adm[-1] == xe
        assert np.all(tent_density(adm, reg)[0] == 0.0)  # admissible by construction
        rl = initial_guess("rail", reg, blobs, (side,), xs, xe, rail)
        sl = slice(blobs[0].first, blobs[0].last + 1)
        assert np.all(rl[sl] == rail[side])
        assert rl[0] == xs and rl[-1] == xe
    with pytest.raises(ValueError):
        initial_guess("random", reg, blobs, (BELOW,), xs, xe, rail)


def test_variational_law_improves_the_functional_and_keeps_the_ends():
    n = 80
    reg = _synthetic_region(n)
    motion = SimpleNamespace(dt=float(reg.times[1] - reg.times[0]), q_start=np.r_[0.1, np.zeros(6)],
                             q_end=np.r_[0.3, np.zeros(6)])
    rail = (0.0, 1.2)
    guess = initial_guess("admissible", reg, reg.blobs(0.1, 0.3), (BELOW,), 0.1, 0.3, rail)
    law, _, _, _ = variational_law(motion, reg, guess, 0.01, rail)
    x = law.positions
    assert x[0] == 0.1 and x[-1] == 0.3
    assert np.all(x >= rail[0]) and np.all(x <= rail[1])
    assert functional(x, reg, 0.01, motion.dt)[0] <= functional(guess, reg, 0.01, motion.dt)[0] + 1e-15
    # from the linear guess, which crosses the region, it gets (nearly) out of it
    motion = SimpleNamespace(dt=motion.dt, q_start=np.r_[0.1, np.zeros(6)], q_end=np.r_[0.9, np.zeros(6)])
    lin = initial_guess("linear", reg, [], (), 0.1, 0.9, rail)
    assert np.any(tent_density(lin, reg)[0] > 0)  # crosses the region
    law, _, _, _ = variational_law(motion, reg, lin, 0.01, rail)
    x = law.positions
    assert x[0] == 0.1 and x[-1] == 0.9
    assert functional(x, reg, 0.01, motion.dt)[0] < functional(lin, reg, 0.01, motion.dt)[0]


# -- two cart axes: the planar functional --------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_twin(tmp_path_factory):
    """A 40 s version of the paper's segment on two axes (y in [-1e-3, 1e-3] m): its problem and motion."""
    path = two_axis_twin(PROGRAMS / "paper_ur10_line.yaml", tmp_path_factory.mktemp("short") / "short.yaml",
                         duration=40, step=0.04)
    program = load_program(path)
    robot, motions = prepare(program)
    return program, robot, motions


def _segment(short_twin, guess="admissible"):
    program, robot, motions = short_twin
    problem = problem_for(program, robot, motions, guess)
    return problem, motions[0]


def test_density_is_the_robots_clearance(short_twin):
    """H = 1 - d / R with d the flange's distance from joint 1's axis as the robot model computes it for
    the carriage at (x, y) (its own forward kinematics), 0 beyond R."""
    problem, motion = _segment(short_twin, "linear")
    density = variational.planar_density(motion, problem.robot.axis_xy, problem.clearance)
    cart = motion.linear_cart(motion.times)
    rows = np.column_stack([cart, np.tile(motion.arm_start, (len(cart), 1))])
    world = problem.robot.flange_poses_world(rows)[:, :3, 3]
    # the flange of the motion law, seen from the axis moved by the carriage
    d = problem.robot.clearance(motion.positions, cart)
    h, _ = density.values(cart)
    assert density.radius == pytest.approx(problem.clearance + variational.DENSITY_PAD, abs=1e-15)
    np.testing.assert_allclose(h, np.maximum(0.0, 1.0 - d / density.radius), atol=1e-12)
    assert (h > 0).sum() > 100  # the linear law runs through the disk on this segment
    # d is the planar distance of the motion law's flange from joint 1's axis moved by the carriage, and at the
    # start that flange is the robot's forward kinematics of the taught joints
    np.testing.assert_allclose(d, np.hypot(*(motion.positions[:, :2] - problem.robot.axis_xy - cart).T),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(world[0], motion.positions[0], rtol=0, atol=1e-9)


def test_planar_functional_gradient_matches_finite_differences(short_twin):
    problem, motion = _segment(short_twin, "linear")
    density = variational.planar_density(motion, problem.robot.axis_xy, problem.clearance)
    rng = np.random.default_rng(7)
    cart = motion.linear_cart(motion.times) + rng.normal(scale=2e-3, size=(len(motion.times), 2))
    value, grad = variational.planar_functional(cart, density, problem.alpha, motion.dt)
    rho = density.centre - cart
    dist = np.hypot(rho[:, 0], rho[:, 1])
    inside = np.flatnonzero(np.abs(dist - density.radius) > 1e-4)  # away from the circle's kink
    samples = np.concatenate([rng.choice(inside[dist[inside] < density.radius], 20, replace=False),
                              rng.choice(inside[dist[inside] > density.radius], 10, replace=False)])
    step = 1e-5  # well inside the 1e-4 m kept from the kink; central differences of a cone and a quadratic
    for i in samples:
        for a in (0, 1):
            plus, minus = cart.copy(), cart.copy()
            plus[i, a] += step
            minus[i, a] -= step
            fd = (variational.planar_functional(plus, density, problem.alpha, motion.dt)[0]
                  - variational.planar_functional(minus, density, problem.alpha, motion.dt)[0]) / (2 * step)
            assert grad[i, a] == pytest.approx(fd, rel=1e-6, abs=1e-10), (i, a)
    # the value is the two-axis eq. (10), time scaled: Riemann sums of the cone density and of alpha |c'|^2
    cone = np.maximum(0.0, 1.0 - dist / density.radius)
    speed = np.diff(cart, axis=0) / motion.dt
    assert value == pytest.approx(motion.dt * cone.sum() + problem.alpha * motion.dt * np.sum(speed**2), rel=1e-12)
    assert cone.sum() > 0  # the density term took part


@pytest.mark.parametrize("guess", ["linear", "admissible", "rail"])
def test_law_never_above_its_initial_guess(short_twin, guess):
    """Whatever the start and wherever L-BFGS-B stops (capped here: from the rail guess it needs thousands
    of iterations, as on one axis), F at the law is at most F at the start, ends and box kept."""
    problem, motion = _segment(short_twin, guess)
    density, start = variational.planar_setup(problem, 0)
    law, iterations, _, _ = variational.planar_variational_law(motion, density, start, problem.alpha,
                                                               problem.travel, max_iterations=400)
    f_start = variational.planar_functional(start, density, problem.alpha, motion.dt)[0]
    f_law = variational.planar_functional(law.positions, density, problem.alpha, motion.dt)[0]
    assert f_law <= f_start
    c = law.positions
    assert c.shape == (len(motion.times), 2)
    np.testing.assert_array_equal(c[0], motion.cart_start)
    np.testing.assert_array_equal(c[-1], motion.cart_end)
    for a, (lo, hi) in enumerate(problem.travel):
        assert np.all((c[:, a] >= lo) & (c[:, a] <= hi))
    if guess == "linear":  # the paper's start runs through the disk: the law must work to leave it
        assert f_start > 10 * f_law and iterations > 10


def test_admissible_and_rail_guesses(short_twin):
    """The admissible guess is outside the density's disk (the taut string) and no dearer than the planar
    law itself; the rail guess keeps the admissible guess's azimuth at every sample, is at least as far
    from the flange, and stays in the box."""
    from cobotplan.cart import planar

    problem, motion = _segment(short_twin, "admissible")
    planar_law = planar.solve(problem).segments[0]
    density, admissible = variational.planar_setup(problem, 0, planar_law)
    f = lambda c: variational.planar_functional(c, density, problem.alpha, motion.dt)[0]  # noqa: E731
    assert f(admissible) <= f(planar_law.positions)
    rho_a = density.centre - admissible
    assert np.hypot(*rho_a[1:-1].T).min() >= density.radius - 1e-8
    rail = variational.planar_initial_guess("rail", motion, density, problem.travel, planar_law.positions)
    rho_r = density.centre - rail
    np.testing.assert_allclose(np.angle(np.exp(1j * (np.arctan2(rho_r[:, 1], rho_r[:, 0])
                                                     - np.arctan2(rho_a[:, 1], rho_a[:, 0])))), 0.0, atol=1e-9)
    assert np.all(np.hypot(*rho_r.T) >= np.hypot(*rho_a.T) - 1e-12)
    assert np.any(np.hypot(*rho_r.T) > np.hypot(*rho_a.T) + 1e-3)  # it does move out
    for a, (lo, hi) in enumerate(problem.travel):
        assert np.all((rail[:, a] >= lo - 1e-15) & (rail[:, a] <= hi + 1e-15))


def test_two_axis_dispatch_and_initial_guesses_plan(short_twin):
    """variational.solve branches on the axes: a (n + 1, 2) law per segment, from each guess."""
    program, robot, motions = short_twin
    for guess in ("admissible", "linear"):
        law = variational.solve(problem_for(program, robot, motions, guess))
        assert law.method == "variational"
        assert law.segments[0].positions.shape == (len(motions[0].times), 2)


# -- L-BFGS-B on scipy's compiled routine ------------------------------------------------------------------


def _scipy_lbfgsb(objective, x0, lower, upper, max_iterations, callback=None):
    from scipy.optimize import minimize

    r = minimize(objective, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lower, upper)), callback=callback,
                 options={"maxiter": max_iterations, "maxcor": variational.LBFGSB_MAXCOR,
                          "ftol": variational.LBFGSB_FTOL, "gtol": variational.LBFGSB_GTOL})
    return r.x, int(r.nit), bool(r.success), str(r.message)


@pytest.mark.parametrize("n, max_iterations", [(1, 100), (7, 100), (60, 20000), (60, 5)])
def test_lbfgsb_is_scipys_minimize_iterate_for_iterate(n, max_iterations):
    """The driver of the compiled routine ends where scipy.optimize.minimize ends, bit for bit, with the same
    iterations, verdict and message, and calls back the same iterates (a nonsmooth bounded problem, some
    unknowns ending on their bounds; with 5 iterations it stops on the cap)."""
    rng = np.random.default_rng(n)
    target = rng.uniform(-1.0, 1.0, n)

    def objective(x):
        return float(np.sum((x - target) ** 4) + 0.1 * np.sum(np.abs(x))), 4 * (x - target) ** 3 + 0.1 * np.sign(x)

    x0, lower, upper = rng.uniform(-1.0, 1.0, n), np.full(n, -0.5), np.full(n, 0.8)
    seen_ours, seen_scipy = [], []
    ours = variational.minimize_lbfgsb(objective, x0, lower, upper, max_iterations, seen_ours.append)
    theirs = _scipy_lbfgsb(objective, x0, lower, upper, max_iterations, seen_scipy.append)
    assert np.array_equal(ours[0], theirs[0]) and ours[1:] == theirs[1:]
    assert len(seen_ours) == len(seen_scipy) == ours[1]
    assert all(np.array_equal(a, b) for a, b in zip(seen_ours, seen_scipy))
    assert np.any(ours[0] == upper) or np.any(ours[0] == lower) or n == 1


def test_lbfgsb_falls_back_to_scipy_optimize(monkeypatch):
    """Without the compiled routine (scipy laid out otherwise) the law is scipy.optimize.minimize's."""
    objective = lambda x: (float(np.sum((x - 0.3) ** 2)), 2 * (x - 0.3))  # noqa: E731
    expected = variational.minimize_lbfgsb(objective, np.zeros(4), np.full(4, -1.0), np.full(4, 0.2), 100)
    monkeypatch.setattr(variational, "_setulb", lambda: None)
    found = variational.minimize_lbfgsb(objective, np.zeros(4), np.full(4, -1.0), np.full(4, 0.2), 100)
    assert np.array_equal(found[0], expected[0]) and found[1:] == expected[1:]
    assert np.all(found[0] == 0.2)


def test_paper_variational_law_is_scipys_and_leaves_scipy_optimize_unimported():
    """On the paper's segment the law is scipy.optimize.minimize's, bit for bit; planning it in a fresh
    process does not import scipy.optimize where scipy's compiled routine has the signature the driver
    knows (scipy >= 1.15), and falls back to it where it has not (older scipy)."""
    import subprocess
    import sys

    program = load_program(PROGRAMS / "paper_ur10_line.yaml")
    robot, motions = prepare(program)
    problem = problem_for(program, robot, motions)
    density, start = variational.setup(problem.segment(0))
    ours = variational.variational_law(motions[0], density, start, problem.alpha, problem.rail)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(variational, "minimize_lbfgsb", _scipy_lbfgsb)
        theirs = variational.variational_law(motions[0], density, start, problem.alpha, problem.rail)
    assert np.array_equal(ours[0].positions, theirs[0].positions) and ours[1:] == theirs[1:]
    code = ("import sys; from cobotplan.plan import plan_program; from cobotplan.program import load_program; "
            f"p = plan_program(load_program({str(PROGRAMS / 'paper_ur10_line.yaml')!r}), 'variational'); "
            "assert p.ok; print('scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(variational._setulb() is None)
