"""cosim.figures: the cheap way of drawing keeps what a figure shows (issue 11)."""

import io

import matplotlib
import numpy as np
import pytest
from PIL import Image

from cosim.figures import log_axes, power_label, save_png, subplots, thin


def test_thin_keeps_every_runs_extremes_in_order():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 74.0, 7401)
    y = np.sin(t) + 0.3 * rng.standard_normal(t.size)
    tx, ty = thin(t, y, columns=500)
    assert len(tx) <= 4 * 500 and len(tx) < len(t) / 3
    assert np.all(np.diff(tx) > 0)  # the points keep their order
    assert (tx[0], ty[0], tx[-1], ty[-1]) == (t[0], y[0], t[-1], y[-1])
    assert ty.max() == y.max() and ty.min() == y.min()
    # every run of consecutive points keeps its own lowest and highest point
    edges = np.arange(0, t.size, -(-t.size // 500))
    for start, stop in zip(edges, list(edges[1:]) + [t.size]):
        inside = (tx >= t[start]) & (tx <= t[stop - 1])
        assert ty[inside].max() == y[start:stop].max() and ty[inside].min() == y[start:stop].min()
    # a thinned point is a point of the line
    assert np.array_equal(ty, y[np.searchsorted(t, tx)])


def test_thin_leaves_a_short_line_and_keeps_a_gap():
    t = np.arange(100.0)
    assert len(thin(t, t, columns=50)[0]) == 100
    y = np.sin(t / 3.0).repeat(100)
    y[5000] = np.nan  # a gap in the line stays a gap
    assert np.isnan(thin(np.arange(y.size), y, columns=100)[1]).any()


def test_save_png_writes_the_pixels_savefig_draws(tmp_path):
    fig, (a1, a2) = subplots(2, 1, figsize=(4, 3), sharex=True)
    a1.plot([0, 1, 2], [0, 1, 0], label="a")
    a1.set_title("title")
    a1.legend()
    a2.plot([0, 1, 2], [1, 0, 1])
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format="png")
    save_png(fig, tmp_path / "f.png")
    ours = np.asarray(Image.open(tmp_path / "f.png"))
    theirs = np.asarray(Image.open(buf))
    assert ours.shape == theirs.shape[:2] + (3,) and (theirs[..., 3] == 255).all()
    assert np.array_equal(ours, theirs[..., :3])
    assert Image.open(tmp_path / "f.png").info["dpi"] == pytest.approx((110, 110), abs=0.05)  # pHYs: per metre
    assert not list(tmp_path.glob(".*.tmp.png"))


def test_the_title_height_setting_stays_inside_the_figures():
    before = matplotlib.rcParams["axes.titley"]
    fig, ax = subplots()
    assert matplotlib.rcParams["axes.titley"] == before
    ax.set_title("t")
    fig.canvas.draw()
    # the title sits just above the axes
    assert 0 <= ax.title.get_window_extent().y0 - ax.bbox.y1 < 15


def test_log_axes_label_decades_in_plain_text_with_minor_ticks_at_2_and_5():
    fig, ax = subplots()
    ax.semilogx(np.logspace(-2, 2, 50), np.arange(50.0))
    log_axes(ax)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert "10⁻¹" in labels and "10⁰" in labels and not any("$" in s for s in labels)
    minor = ax.xaxis.get_minorticklocs()
    within = minor[(minor > 1.0) & (minor < 10.0)]
    assert np.allclose(within, [2.0, 5.0])
    assert power_label(-100.0) == "\u221210²" and power_label(0.5) == "0.5"


def _pixels(fig):
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def _draw_two_panels(fig, a1, a2, log=False):
    t = np.linspace(0.05, 60.0, 3000)
    plot = a1.semilogx if log else a1.plot
    plot(t, np.sin(t), "k--", label="reference")
    a1.set_title("Kp = 0.2, TL = 0.3 s")
    a1.legend(loc="best")
    a1.grid(True, alpha=0.3)
    (a2.semilogx if log else a2.plot)(t, np.cos(t) * 40.0, "C1")
    a2.set_ylabel("pilot demand (deg)")
    a2.set_xlabel("time (s)")
    a2.grid(True, which="both", alpha=0.3)
    if log:
        log_axes(a1, a2)
    fig.tight_layout()


@pytest.mark.parametrize("kind", ["comparison", "bode", "inverse"])
def test_a_figure_made_ahead_draws_the_pixels_of_a_fresh_one(kind):
    from cosim import figures

    figures.discard()  # not the figures other tests gave back (made without their ticks)
    figures.make_ahead()
    ahead = [figures.figure(kind) for _ in range(figures.KINDS[kind]["count"])]
    assert all(len(f[1][0].xaxis.majorTicks) >= 12 for f in ahead)  # made with their ticks
    fresh = figures.figure(kind)  # none left ahead: a new one
    assert fresh[0] not in [f[0] for f in ahead] and len(fresh[1][0].xaxis.majorTicks) < 12
    for fig, (a1, a2) in (ahead[0], fresh):
        _draw_two_panels(fig, a1, a2, log=kind == "bode")
    assert np.array_equal(_pixels(ahead[0][0]), _pixels(fresh[0]))


def test_the_landscape_kind_has_the_colorbar_figure_colorbar_makes():
    from cosim import figures

    k, t = np.meshgrid(np.linspace(0.1, 0.3, 11), np.linspace(0.1, 0.6, 11))
    J = np.log10(1.0 + (k - 0.2) ** 2 + (t - 0.3) ** 2)
    figures.make_ahead()
    fig, ax, cax, kw = figures.figure("landscape")
    cs = ax.contourf(k, t, J, levels=8)
    fig.colorbar(cs, cax=cax, label="log10 cost", **kw)
    fig.tight_layout()
    ref, rax = subplots(**figures.KINDS["landscape"]["args"])
    cs = rax.contourf(k, t, J, levels=8)
    ref.colorbar(cs, ax=rax, label="log10 cost")
    ref.tight_layout()
    assert np.array_equal(_pixels(fig), _pixels(ref))


def _draw_other(fig, a1, a2, log=False):
    t = np.linspace(0.1, 90.0, 500)
    for k in range(3):
        (a1.semilogx if log else a1.plot)(t, k * np.cos(t) * 1000.0, label=f"line {k}")
        (a2.semilogx if log else a2.plot)(t, -t, "r:")
    a1.axvline(3.0, color="C3", ls="--")
    a1.set_title("another title, longer than the first one")
    a1.legend(loc="upper right")
    a1.set_ylabel("other (unit)")
    a2.set_xlabel("other x")
    fig.tight_layout()


@pytest.mark.parametrize("kind", ["comparison", "bode", "inverse"])
def test_a_figure_given_back_draws_the_pixels_of_a_fresh_one(kind, tmp_path):
    from cosim import figures

    log = kind == "bode"
    figures.discard()
    fresh = figures.figure(kind)
    _draw_two_panels(*fresh[:1], *fresh[1], log=log)
    want = _pixels(fresh[0])
    used = figures.figure(kind)
    _draw_other(used[0], *used[1], log=log)
    save_png(used[0], tmp_path / "other.png")
    figures.release(used[0])
    again = figures.figure(kind)
    assert again[0] is used[0]  # the same figure, emptied
    assert not again[1][0].lines and again[1][0].get_legend() is None and again[1][0].get_title() == ""
    _draw_two_panels(again[0], *again[1], log=log)
    assert np.array_equal(_pixels(again[0]), want)
    figures.discard()


def _draw_landscape(fig, ax, cax, kw, shift=0.0):
    """What cosim.landscape.write draws: filled contours and their colorbar, labelled contour
    lines, markers and a legend."""
    from cosim.figlayout import layout

    k, t = np.meshgrid(np.linspace(0.1, 0.3, 11), np.linspace(0.1, 0.6, 11))
    J = np.log10(1.0 + (k - 0.2 - shift) ** 2 + (t - 0.3) ** 2 + shift)
    cs = ax.contourf(k, t, J, levels=8 + int(10 * shift))
    fig.colorbar(cs, cax=cax, label=f"log10 cost {shift}", **kw)
    c0 = ax.contour(k, t, J, levels=[J.mean()], colors="r", linewidths=2)
    ax.clabel(c0, fmt={J.mean(): "a label"}, fontsize=8)
    ax.plot(0.2 + shift / 10, 0.3, "rx", ms=12, mew=3, label=f"optimum {shift}")
    ax.set_xlabel("Kp (-)")
    ax.set_ylabel("TL (s)")
    ax.set_title(f"a title {shift}")
    ax.legend(loc="lower left", fontsize=8)
    layout(fig)


def test_a_landscape_given_back_draws_the_pixels_of_a_fresh_one(tmp_path):
    from cosim import figures

    figures.discard()
    fresh = figures.figure("landscape")
    _draw_landscape(*fresh)
    want = _pixels(fresh[0])
    used = figures.figure("landscape")
    _draw_landscape(*used, shift=0.5)
    save_png(used[0], tmp_path / "other.png")
    figures.release(used[0])
    again = figures.figure("landscape")
    assert again[0] is used[0] and again[1] is used[1]  # the same figure and axes, a new colorbar
    assert again[2] is not used[2] and again[0].axes == [again[1], again[2]]
    assert not again[1].collections and not again[1].texts and again[1].get_legend() is None
    _draw_landscape(*again)
    assert np.array_equal(_pixels(again[0]), want)
    figures.discard()


def test_a_figure_not_of_figure_is_not_given_back():
    from cosim import figures

    figures.discard()
    other = subplots(2, 1, **{k: v for k, v in figures.KINDS["comparison"]["args"].items() if k not in ("nrows", "ncols")})[0]
    figures.release(other)  # not one of figure(): not kept
    assert figures.figure("comparison")[0] is not other
