"""The Cartesian motion law (cobotplan.motion): timing laws, sampling, line/arc geometry, slerp.

Every expected value is computed here from first principles (closed forms, an
independent circumcentre solve, scipy's Slerp), never copied from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation, Slerp

from cobotplan.motion import Primitive, segment_motion, timing

LAWS = ("linear", "quintic", "trapezoidal")
RAMP = 0.2  # program-format.md: 20 % ramps for the trapezoidal law


# -- timing laws -----------------------------------------------------------------------


@pytest.mark.parametrize("law", LAWS)
def test_timing_ends_and_monotone(law):
    tau = np.linspace(0.0, 1.0, 20001)
    s = timing(law, tau)
    assert s[0] == 0.0
    assert s[-1] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(s) >= 0.0), "s(τ) never goes backwards"
    assert np.all(np.diff(s)[1:-1] > 0.0), "s(τ) strictly increasing inside (0, 1)"
    assert np.all((s >= 0.0) & (s <= 1.0))


@pytest.mark.parametrize("law", LAWS)
def test_timing_is_symmetric(law):
    """All three laws are time-symmetric: s(1 - τ) = 1 - s(τ)."""
    tau = np.random.default_rng(0).uniform(0.0, 1.0, 1000)
    assert np.allclose(timing(law, 1.0 - tau), 1.0 - timing(law, tau), atol=1e-14)


def test_timing_clips_outside_unit_interval():
    for law in LAWS:
        s = timing(law, np.array([-0.5, -1e-3, 1.0 + 1e-3, 7.0]))
        assert np.array_equal(s[:2], [0.0, 0.0])
        assert np.allclose(s[2:], 1.0, atol=1e-15)


def test_timing_unknown_law_raises():
    with pytest.raises(ValueError):
        timing("cubic", np.array([0.5]))


def test_linear_law_is_identity():
    tau = np.random.default_rng(1).uniform(0.0, 1.0, 100)
    assert np.array_equal(timing("linear", tau), tau)


@pytest.mark.parametrize("law", ["quintic", "trapezoidal"])
def test_rest_laws_start_and_stop_at_rest(law):
    for h in (1e-3, 1e-4):
        v_start = (timing(law, np.array([h]))[0] - timing(law, np.array([0.0]))[0]) / h
        v_end = (timing(law, np.array([1.0]))[0] - timing(law, np.array([1.0 - h]))[0]) / h
        # at rest: the one-sided difference quotient vanishes with h (O(h) or better)
        assert abs(v_start) <= 10.0 * h and abs(v_end) <= 10.0 * h


def test_linear_law_does_not_start_at_rest():
    h = 1e-4
    assert timing("linear", np.array([h]))[0] / h == pytest.approx(1.0)


def test_quintic_velocity_matches_closed_form():
    """ds/dτ = 30 τ² (1 - τ)² (derivative of 10τ³ - 15τ⁴ + 6τ⁵)."""
    tau = np.linspace(0.01, 0.99, 99)
    h = 1e-6
    fd = (timing("quintic", tau + h) - timing("quintic", tau - h)) / (2 * h)
    assert np.allclose(fd, 30.0 * tau**2 * (1.0 - tau) ** 2, atol=1e-8)


def test_trapezoidal_constant_acceleration_then_cruise():
    h = 1e-3
    # ramp-up: second differences constant on [0, 0.2]
    tau = np.arange(0.0, RAMP - 2 * h + 1e-12, h)
    d2 = (timing("trapezoidal", tau + 2 * h) - 2 * timing("trapezoidal", tau + h)
          + timing("trapezoidal", tau)) / h**2
    acc = d2.mean()
    assert acc > 0.0
    assert np.allclose(d2, acc, rtol=1e-6)
    # ramp-down: same magnitude, opposite sign
    tau = np.arange(1.0 - RAMP, 1.0 - 2 * h + 1e-12, h)
    d2 = (timing("trapezoidal", tau + 2 * h) - 2 * timing("trapezoidal", tau + h)
          + timing("trapezoidal", tau)) / h**2
    assert np.allclose(d2, -acc, rtol=1e-6)
    # cruise: constant speed on [0.2, 0.8], equal to acc * 0.2 (velocity continuous)
    tau = np.arange(RAMP, 1.0 - RAMP - h + 1e-12, h)
    d1 = (timing("trapezoidal", tau + h) - timing("trapezoidal", tau)) / h
    assert np.allclose(d1, d1.mean(), rtol=1e-9)
    assert d1.mean() == pytest.approx(acc * RAMP, rel=1e-6)
    # and s(1) = 1 fixes the cruise speed: area under the trapezoid = v (1 - RAMP) = 1
    assert d1.mean() == pytest.approx(1.0 / (1.0 - RAMP), rel=1e-9)


def test_trapezoidal_velocity_is_continuous_at_the_breakpoints():
    h = 1e-7
    for b in (RAMP, 1.0 - RAMP):
        left = (timing("trapezoidal", np.array([b]))[0] - timing("trapezoidal", np.array([b - h]))[0]) / h
        right = (timing("trapezoidal", np.array([b + h]))[0] - timing("trapezoidal", np.array([b]))[0]) / h
        assert left == pytest.approx(right, rel=1e-5)


# -- line ------------------------------------------------------------------------------


def test_line_positions():
    a, b = np.array([0.3, -0.2, 1.1]), np.array([-0.4, 0.5, 0.9])
    prim = Primitive.line(a, b)
    s = np.linspace(0.0, 1.0, 11)
    pos = prim.position(s)
    assert pos.shape == (11, 3)
    assert np.allclose(pos[0], a, atol=1e-15) and np.allclose(pos[-1], b, atol=1e-15)
    expected = np.array([(1 - si) * a + si * b for si in s])
    assert np.allclose(pos, expected, atol=1e-14)
    # equal steps along the segment
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.allclose(steps, np.linalg.norm(b - a) / 10, atol=1e-14)
    assert not prim.is_arc


def test_line_distance():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    prim = Primitive.line(a, b)
    s = np.linspace(0, 1, 7)
    assert np.allclose(prim.distance(prim.position(s)), 0.0, atol=1e-15)
    pts = np.array([[0.5, 0.3, 0.0], [0.2, 0.0, -0.25], [0.7, 0.3, 0.4],  # perpendicular offsets
                    [1.5, 0.0, 0.0], [2.0, 1.0, 0.0],  # beyond the end
                    [-0.3, 0.4, 0.0]])  # before the start
    want = [0.3, 0.25, 0.5, 0.5, math.hypot(1.0, 1.0), 0.5]
    assert np.allclose(prim.distance(pts), want, atol=1e-15)


# -- arc -------------------------------------------------------------------------------


def _circumcentre(a, b, c):
    """Independent: solve |x-a|=|x-b|=|x-c| in the plane of the three points."""
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n)
    m = np.array([2 * (b - a), 2 * (c - a), n])
    rhs = np.array([b @ b - a @ a, c @ c - a @ a, n @ a])
    return np.linalg.solve(m, rhs), n


def _plane_frame(n):
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _arc_points(centre, radius, n, angles):
    e1, e2 = _plane_frame(n)
    return np.array([centre + radius * (math.cos(t) * e1 + math.sin(t) * e2) for t in angles])


def _expected_sweep(a, b, c, centre, n):
    """Angle from a to c measured in the sense that meets b first (independent)."""
    u = a - centre

    def ang(p):
        v = p - centre
        return math.atan2(np.cross(u, v) @ n, u @ v) % (2 * math.pi)

    ab, ac = ang(b), ang(c)
    return ac if ab < ac else 2 * math.pi - ac


def _arc_cases():
    rng = np.random.default_rng(3)
    cases = []
    # hand-made: quarter circle, 3/4 circle (sweep > π), clockwise 3/4, near-full circle
    cases.append(([1, 0, 0], [math.cos(0.7), math.sin(0.7), 0], [0, 1, 0], math.pi / 2))
    cases.append(([1, 0, 0], [-1, 0, 0], [0, 1, 0], 1.5 * math.pi))
    cases.append(([1, 0, 0], [0, -1, 0], [0, 1, 0], 1.5 * math.pi))
    cases.append(([1, 0, 0], [-1, 0, 0], [math.cos(-0.1), math.sin(-0.1), 0], 2 * math.pi - 0.1))
    cases.append(([1, 0, 0], [math.cos(0.05), math.sin(0.05), 0], [math.cos(0.1), math.sin(0.1), 0], 0.1))
    # random circles in random planes, via at a random fraction of a random sweep
    for _ in range(20):
        centre = rng.uniform(-1, 1, 3)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        radius = float(rng.uniform(0.05, 1.0))
        sweep = float(rng.uniform(0.2, 2 * math.pi - 0.2))
        t0 = float(rng.uniform(-math.pi, math.pi))
        f = float(rng.uniform(0.1, 0.9))
        a, b, c = _arc_points(centre, radius, n, [t0, t0 + f * sweep, t0 + sweep])
        cases.append((a, b, c, sweep))
    return cases


@pytest.mark.parametrize("a, b, c, sweep", _arc_cases())
def test_arc_geometry(a, b, c, sweep):
    a, b, c = (np.asarray(p, dtype=float) for p in (a, b, c))
    prim = Primitive.arc(a, b, c)
    centre, n = _circumcentre(a, b, c)
    radius = np.linalg.norm(a - centre)
    assert prim.is_arc
    assert np.allclose(prim.center, centre, atol=1e-10)
    assert prim.sweep == pytest.approx(sweep, abs=1e-9)
    assert prim.sweep == pytest.approx(_expected_sweep(a, b, c, centre, n), abs=1e-9)

    s = np.linspace(0.0, 1.0, 4001)
    pos = prim.position(s)
    assert np.allclose(pos[0], a, atol=1e-12)
    assert np.allclose(pos[-1], c, atol=1e-10)
    # on the circle and in its plane
    assert np.allclose(np.linalg.norm(pos - centre, axis=1), radius, atol=1e-10)
    assert np.allclose((pos - centre) @ n, 0.0, atol=1e-10)
    # constant angular speed in s: chord lengths equal
    chords = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.allclose(chords, 2 * radius * math.sin(sweep / 4000 / 2), atol=1e-10)
    # through the via at some s in (0, 1)
    k = int(np.argmin(np.linalg.norm(pos - b, axis=1)))
    res = minimize_scalar(lambda x: float(np.linalg.norm(prim.position(np.array([x]))[0] - b)),
                          bounds=(max(s[k] - 1e-3, 0.0), min(s[k] + 1e-3, 1.0)), method="bounded",
                          options={"xatol": 1e-13})
    assert res.fun < 1e-7
    assert 0.0 < res.x < 1.0


@pytest.mark.parametrize("via", [[0.5, 0.0, 0.0], [2.0, 0.0, 0.0], [-1.0, 0.0, 0.0],
                                 [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1e-14, 0.0]])
def test_arc_collinear_or_coincident_via_raises(via):
    with pytest.raises(ValueError):
        Primitive.arc([0.0, 0.0, 0.0], via, [1.0, 0.0, 0.0])


def test_arc_distance_on_path_and_offsets():
    # circle radius 0.5 about (0.2, -0.1, 1.0) in the plane z = 1, from angle 0 to 1.5π (via at π)
    centre = np.array([0.2, -0.1, 1.0])
    r = 0.5

    def pt(t):
        return centre + r * np.array([math.cos(t), math.sin(t), 0.0])

    prim = Primitive.arc(pt(0.0), pt(math.pi), pt(1.5 * math.pi))
    s = np.linspace(0.0, 1.0, 101)
    assert np.allclose(prim.distance(prim.position(s)), 0.0, atol=1e-12)
    # radial and normal offsets at angles on the arc: distance hypot(δr, h)
    for t, dr, h in [(0.3, 0.1, 0.0), (2.0, -0.2, 0.05), (4.5, 0.0, -0.3), (math.pi, 0.4, 0.3)]:
        p = centre + (r + dr) * np.array([math.cos(t), math.sin(t), 0.0]) + np.array([0, 0, h])
        assert prim.distance(p[None])[0] == pytest.approx(math.hypot(dr, h), abs=1e-12)
    # angle outside the arc (the missing quarter): nearest is an endpoint
    for t in (1.6 * math.pi, 1.9 * math.pi):
        p = centre + 0.7 * np.array([math.cos(t), math.sin(t), 0.0])
        want = min(np.linalg.norm(p - pt(0.0)), np.linalg.norm(p - pt(1.5 * math.pi)))
        assert prim.distance(p[None])[0] == pytest.approx(want, abs=1e-12)


def test_arc_distance_against_dense_sampling():
    """Brute force: nearest of 20001 arc samples, refined by a 1-D search around it."""
    rng = np.random.default_rng(4)
    for a, b, c, _ in _arc_cases()[:12]:
        prim = Primitive.arc(a, b, c)
        s = np.linspace(0.0, 1.0, 20001)
        dense = prim.position(s)
        radius = np.linalg.norm(np.asarray(a, float) - prim.center)
        pts = prim.center + rng.normal(scale=radius, size=(15, 3))
        got = prim.distance(pts)
        for p, g in zip(pts, got):
            k = int(np.argmin(np.linalg.norm(dense - p, axis=1)))
            res = minimize_scalar(lambda x, prim=prim, p=p: float(np.linalg.norm(prim.position(np.array([x]))[0] - p)),
                                  bounds=(s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]), method="bounded",
                                  options={"xatol": 1e-12})
            want = min(res.fun, float(np.linalg.norm(dense[k] - p)))
            assert g == pytest.approx(want, abs=1e-9)


# -- segment_motion: sampling and orientation --------------------------------------------


def _random_rotation(rng, max_angle=math.pi):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return pin.exp3(axis * rng.uniform(0.0, max_angle))


def _angle(r):
    """Rotation angle [rad] from the trace (independent of pinocchio's log)."""
    return math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0)))


def _motion(law="linear", move="line", t0=0.0, duration=2.0, step=0.01, seed=5, via=None,
            p0=(0.5, -0.3, 1.2), p1=(0.8, 0.4, 1.0)):
    rng = np.random.default_rng(seed)
    r0, r1 = _random_rotation(rng), _random_rotation(rng)
    pose0, pose1 = pin.SE3(r0, np.array(p0, float)), pin.SE3(r1, np.array(p1, float))
    q0, q1 = np.zeros(7), np.ones(7)
    return segment_motion(1, "A", "B", q0, q1, pose0, pose1, move, via, law, t0, duration, step), pose0, pose1


@pytest.mark.parametrize("t0, duration, step", [(0.0, 200.0, 200.0 / 5067), (0.1 + 0.2, 200.0 / 3.0, 0.07),
                                                (13.7, 1.0, 0.3), (1e3, 0.5, 1.0)])
def test_segment_samples(t0, duration, step):
    motion, _, _ = _motion(t0=t0, duration=duration, step=step)
    n = math.ceil(duration / step - 1e-9 * max(1.0, duration / step))
    assert len(motion.times) == n + 1
    assert motion.times[0] == t0
    assert motion.times[-1] == t0 + duration
    assert motion.t1 == t0 + duration
    gaps = np.diff(motion.times)
    assert np.all(gaps > 0.0)
    assert np.allclose(gaps, duration / n, rtol=1e-9, atol=1e-12 * max(1.0, abs(t0)))
    assert gaps.max() <= step * (1 + 1e-9) + 1e-12 * max(1.0, abs(t0))
    assert motion.dt == pytest.approx(duration / n)
    assert motion.positions.shape == (n + 1, 3) and motion.rotations.shape == (n + 1, 3, 3)


@pytest.mark.parametrize("law", LAWS)
def test_segment_positions_follow_timing_law(law):
    motion, pose0, pose1 = _motion(law=law, duration=3.0, step=0.05)
    tau = (motion.times - motion.t0) / motion.duration
    if law == "linear":
        s = tau
    elif law == "quintic":
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    else:
        a = 1.0 / (RAMP * (1 - RAMP))
        s = np.where(tau < RAMP, 0.5 * a * tau**2,
                     np.where(tau <= 1 - RAMP, 0.5 * a * RAMP**2 + a * RAMP * (tau - RAMP),
                              1 - 0.5 * a * (1 - tau) ** 2))
    p0, p1 = pose0.translation, pose1.translation
    assert np.allclose(motion.positions, p0 + s[:, None] * (p1 - p0), atol=1e-14)
    assert np.array_equal(motion.positions[0], p0) and np.array_equal(motion.positions[-1], p1)


def test_segment_arc_positions():
    centre = np.array([0.6, 0.0, 1.0])
    r = 0.3
    p0, via, p1 = (centre + r * np.array([math.cos(t), math.sin(t), 0.0]) for t in (0.0, 2.0, 4.0))
    motion, _, _ = _motion(move="arc", via=via, p0=p0, p1=p1, duration=4.0, step=0.01)
    d = np.linalg.norm(motion.positions - centre, axis=1)
    assert np.allclose(d, r, atol=1e-12)
    assert np.allclose(motion.positions[:, 2], 1.0, atol=1e-12)
    ang = np.unwrap(np.arctan2(motion.positions[:, 1] - centre[1], motion.positions[:, 0] - centre[0]))
    assert ang[-1] - ang[0] == pytest.approx(4.0, abs=1e-12)  # the long way, through the via
    assert np.all(np.diff(ang) > 0)


@pytest.mark.parametrize("law", LAWS)
def test_orientation_is_the_geodesic(law):
    motion, pose0, pose1 = _motion(law=law, duration=2.0, step=0.02, seed=11)
    r0, r1 = pose0.rotation, pose1.rotation
    theta = _angle(r0.T @ r1)
    s = timing(law, (motion.times - motion.t0) / motion.duration)
    # ends exact
    assert np.array_equal(motion.rotations[0], r0)
    assert np.array_equal(motion.rotations[-1], r1)
    # angle from R0 grows linearly in s, angle to R1 shrinks linearly
    from_start = np.array([_angle(r0.T @ r) for r in motion.rotations])
    to_end = np.array([_angle(r.T @ r1) for r in motion.rotations])
    assert np.allclose(from_start, s * theta, atol=1e-7)
    assert np.allclose(to_end, (1 - s) * theta, atol=1e-7)
    # every sample is a proper rotation and agrees with scipy's slerp
    for r in motion.rotations:
        assert np.allclose(r.T @ r, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1.0)
    ref = Slerp([0.0, 1.0], Rotation.from_matrix([r0, r1]))(s).as_matrix()
    assert np.allclose(motion.rotations, ref, atol=1e-9)


def test_orientation_interpolates_near_half_turn():
    """θ close to π: still the short geodesic, angle linear in s."""
    rng = np.random.default_rng(12)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    r0 = _random_rotation(rng)
    r1 = r0 @ pin.exp3(axis * (math.pi - 1e-3))
    pose0, pose1 = pin.SE3(r0, np.zeros(3)), pin.SE3(r1, np.ones(3))
    motion = segment_motion(1, "A", "B", np.zeros(7), np.zeros(7), pose0, pose1, "line", None,
                            "linear", 0.0, 1.0, 0.05)
    s = (motion.times - motion.t0) / motion.duration
    from_start = np.array([_angle(r0.T @ r) for r in motion.rotations])
    assert np.allclose(from_start, s * (math.pi - 1e-3), atol=1e-6)


def test_position_and_rotation_at_arbitrary_times():
    motion, pose0, pose1 = _motion(law="quintic", t0=5.0, duration=2.0, step=0.1)
    t = np.array([5.0, 5.37, 6.0, 6.91, 7.0])
    tau = (t - 5.0) / 2.0
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    p0, p1 = pose0.translation, pose1.translation
    assert np.allclose(motion.position_at(t), p0 + s[:, None] * (p1 - p0), atol=1e-14)
    ref = Slerp([0.0, 1.0], Rotation.from_matrix([pose0.rotation, pose1.rotation]))(s).as_matrix()
    assert np.allclose(motion.rotation_at(t), ref, atol=1e-9)
    poses = motion.poses()
    assert len(poses) == len(motion.times)
    assert np.allclose(poses[3].translation, motion.positions[3])


def test_collinear_arc_via_raises_in_segment_motion():
    p0, p1 = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        _motion(move="arc", via=[0.5, 0.0, 1.0], p0=p0, p1=p1)
