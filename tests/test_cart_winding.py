"""The free directions round the flange (cobotplan.cart.winding): ``free_arcs`` of a travel box outside two
disks, against points sampled along 720 rays."""

from __future__ import annotations

import math

import numpy as np

from cobotplan.cart.winding import free_arcs


def test_free_arcs_against_rays():
    """The free directions of a box outside two disks, against points sampled along 720 rays (directions
    within 10 mrad of a reported boundary are not judged: the free part of such a ray is thinner than the
    sampling)."""
    rng = np.random.default_rng(11)
    m = 40
    centre = rng.uniform(-0.5, 0.5, (m, 2))
    size = rng.uniform(0.05, 1.0, (m, 2))
    lo, hi = centre - size / 2, centre + size / 2
    radius = rng.uniform(0.05, 0.4, m)
    offset = rng.uniform(-0.1, 0.1, (m, 2))
    offset_radius = np.where(rng.random(m) < 0.5, np.hypot(*offset.T) + rng.uniform(0.01, 0.2, m), 0.0)
    arcs = free_arcs(lo, hi, radius, offset, offset_radius)
    theta = np.linspace(-math.pi, math.pi, 721)[:-1]
    u = np.column_stack([np.cos(theta), np.sin(theta)])
    free_counts = []
    for k in range(m):
        far = float(np.max(np.hypot(*np.array([[x, y] for x in (lo[k, 0], hi[k, 0]) for y in (lo[k, 1], hi[k, 1])]).T)))
        points = np.linspace(0.0, far, 1500)[None, :, None] * u[:, None, :]
        inside_box = np.all((points >= lo[k]) & (points <= hi[k]), axis=2)
        outside = np.hypot(points[..., 0], points[..., 1]) > radius[k]
        if offset_radius[k] > 0:
            outside &= np.hypot(points[..., 0] - offset[k, 0], points[..., 1] - offset[k, 1]) > offset_radius[k]
        sampled = np.any(inside_box & outside, axis=1)
        reported = np.zeros(len(theta), bool)
        near_edge = np.zeros(len(theta), bool)
        for g in range(int(arcs.count[k])):
            a, b = arcs.lo[k, g], arcs.hi[k, g]
            reported |= ((theta - a) % (2 * math.pi)) <= b - a
            for edge in (a, b):
                near_edge |= np.abs(np.angle(np.exp(1j * (theta - edge)))) < 1e-2
        if arcs.full[k]:
            reported[:] = True
            near_edge[:] = False
        assert np.array_equal(sampled[~near_edge], reported[~near_edge]), k
        free_counts.append(int(arcs.count[k]) if not arcs.full[k] else -1)
    assert {-1, 1, 2} <= set(free_counts)  # the cases cover a full circle, one arc and split arcs
