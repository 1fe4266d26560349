"""The report's figures: thinning to the pixels a line covers, and log-axis labels without mathtext."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cobotplan.outputs import plots


def _columns_of(x, span, pixels):
    (lo, hi), (left, width) = span, pixels
    return np.floor(left + (x - lo) / (hi - lo) * width).astype(int)


def test_each_pixel_column_keeps_its_ends_and_every_series_extremes():
    """Brute force per column: the kept samples hold the column's first and last sample and,
    for every series, its lowest and highest finite value; both sides of every gap are kept."""
    rng = np.random.default_rng(3)
    n, pixels = 20_000, (12.4, 300.0)
    x = np.sort(rng.uniform(0.0, 10.0, n))
    a = np.cumsum(rng.normal(size=n))
    b = np.sin(x * 7) + rng.normal(scale=0.1, size=n)
    b[5000:5400] = np.nan  # a gap
    b[12345] = np.nan
    keep = plots._pixel_samples(x, [a, b], (0.0, 10.0), pixels)
    assert np.all(np.diff(keep) > 0) and len(keep) < n / 4
    col = _columns_of(x, (0.0, 10.0), pixels)
    kept = np.zeros(n, bool)
    kept[keep] = True
    for c in np.unique(col):
        members = np.flatnonzero(col == c)
        assert kept[members[0]] and kept[members[-1]]
        for y in (a, b):
            finite = members[np.isfinite(y[members])]
            if len(finite):
                assert y[finite].min() == np.nanmin(y[keep[col[keep] == c]])
                assert y[finite].max() == np.nanmax(y[keep[col[keep] == c]])
    for i in (4999, 5000, 5399, 5400, 12344, 12345, 12346):
        assert kept[i], i


def test_few_samples_per_column_are_all_kept():
    x = np.linspace(0.0, 1.0, 1000)
    assert np.array_equal(plots._pixel_samples(x, [np.sin(x)], (0.0, 1.0), (50.0, 300.0)), np.arange(1000))


def _render(x, y) -> np.ndarray:
    plots._matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 3.0), dpi=plots.DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.1, 0.1, 0.8, 0.8))
    ax.plot(x, y, color="C0", linewidth=1.2)
    ax.set_xlim(0.0, 10.0)
    ax.set_ylim(-1.1, 1.1)
    ax.set_axis_off()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(int), plots._pixels(fig, ax)


def _near(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one pixel in every direction."""
    out = mask.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    return out


@pytest.mark.parametrize("shape", ["random walk", "wiggle", "fine wiggle", "square wave"])
def test_a_thinned_line_draws_within_a_pixel_of_the_whole_line(shape):
    """50,000 samples on a 528-pixel-wide axes, drawn from all samples and from the kept ones:
    every pixel that one drawing inks strongly, the other inks within one pixel of it, and
    most pixels are the same."""
    x = np.linspace(0.0, 10.0, 50_000)
    if shape == "random walk":
        y = np.cumsum(np.random.default_rng(0).normal(size=len(x)))
        y = (y - y.min()) / np.ptp(y) * 2.0 - 1.0
    else:
        y = {"wiggle": 0.6 * np.sin(3 * x) + 0.3 * np.sin(40 * x),
             "fine wiggle": 0.6 * np.sin(3 * x) + 0.3 * np.sin(400 * x),
             "square wave": 0.9 * np.sign(np.sin(5 * x))}[shape]
    full, pixels = _render(x, y)
    keep = plots._pixel_samples(x, [y], (0.0, 10.0), pixels)
    assert len(keep) < len(x) / 10
    thin, _ = _render(x[keep], y[keep])
    ink_full, ink_thin = 255 - full.min(axis=2), 255 - thin.min(axis=2)
    assert np.all(_near(ink_thin > 32)[ink_full > 128]) and np.all(_near(ink_full > 32)[ink_thin > 128])
    assert np.count_nonzero(np.abs(full - thin).max(axis=2) > 16) < 0.02 * full.shape[0] * full.shape[1]


@pytest.mark.parametrize(("value", "label"), [(1e-3, "10⁻³"), (1.0, "10⁰"), (10.0, "10¹"), (1e-12, "10⁻¹²"),
                                              (0.5, ""), (0.0, ""), (-1.0, "")])
def test_log_labels_are_powers_of_ten_in_plain_text(value, label):
    assert plots._power_of_ten_formatter()(value, 0) == label


def test_the_speed_figure_draws_without_mathtext(monkeypatch):
    """The speed figure's log axis labels are plain text: matplotlib's mathtext parser is never asked."""
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    plots._matplotlib()
    import matplotlib.mathtext

    def refuse(*args, **kwargs):
        raise AssertionError("mathtext used")

    monkeypatch.setattr(matplotlib.mathtext.MathTextParser, "parse", refuse)
    plan = plan_program(load_program(Path(__file__).resolve().parent.parent / "programs" / "paper_ur10_line.yaml"))
    seg = plan.segments[0]
    fig = plots.segment_speed_figure(plan, seg, seg.joints)
    assert plots.png_bytes(fig)[:8] == b"\x89PNG\r\n\x1a\n"
    labels = [t.get_text() for t in fig.axes[0].get_yticklabels() if t.get_text()]
    assert "10⁻³" in labels and "10⁰" in labels
