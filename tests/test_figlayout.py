"""cosim.figlayout: tight_layout's margins from text metrics, on the figures the package draws."""

import matplotlib
import numpy as np
import pytest

from cosim import figures
from cosim.figlayout import layout, tight_margins

WITHIN_PX = 3.0  # measured on a study's 60 figures: at most 2.6 px from tight_layout's


def _against_tight_layout(fig):
    ours = tight_margins(fig)
    assert ours is not None
    fig.tight_layout()
    sp = fig.subplotpars
    w, h = fig.get_size_inches() * fig.dpi
    for key, size in (("left", w), ("right", w), ("top", h), ("bottom", h)):
        assert abs(ours[key] - getattr(sp, key)) * size <= WITHIN_PX, (key, ours[key], getattr(sp, key))
    if "hspace" in ours:  # the gap between rows (pixels)
        n = len(fig.axes)

        def gap(top, bottom, hspace):
            return hspace * (top - bottom) * h / (n + hspace * (n - 1))
        assert abs(gap(ours["top"], ours["bottom"], ours["hspace"]) - gap(sp.top, sp.bottom, sp.hspace)) <= WITHIN_PX


def _two_panels(kind, log=False, scale=1.0):
    fig, (a1, a2) = figures.figure(kind)
    t = np.logspace(-2, 2, 800) if log else np.linspace(0.0, 25.0, 2500)
    draw = a1.semilogx if log else a1.plot
    draw(t, scale * np.sin(t), "k--", label="reference (command)")
    a1.set_ylabel("attitude change (deg)")
    a1.set_title("Kp = 0.2043, TL = 0.388 s, TI = 0.100 s, J = 21.33 deg^2")
    a1.legend(loc="best")
    (a2.semilogx if log else a2.plot)(t, -1200.0 * np.abs(np.cos(t)), "C1")
    a2.set_ylabel("pilot demand on theta_1s (deg)")
    a2.set_xlabel("time (s)")
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
    if log:
        figures.log_axes(a1, a2)
    return fig


@pytest.mark.parametrize("kind,log,scale", [("comparison", False, 1.0), ("comparison", False, 1234.5),
                                            ("inverse", False, 0.01), ("bode", True, 20.0)])
def test_the_margins_are_tight_layouts_within_three_pixels(kind, log, scale):
    _against_tight_layout(_two_panels(kind, log, scale))


def test_a_colorbar_beside_its_axes_is_laid_out_as_tight_layout_does():
    fig, ax, cax, kw = figures.figure("landscape")
    k, t = np.meshgrid(np.linspace(0.1, 0.3, 11), np.linspace(0.1, 0.6, 11))
    cs = ax.contourf(k, t, np.log10(1.0 + 50 * k + t), levels=12)
    fig.colorbar(cs, cax=cax, label="log10 cost J (deg^2)", **kw)
    ax.set_xlabel("Kp (-)")
    ax.set_ylabel("TL (s)")
    ax.set_title("quick-hop L2 (pitch): cost over Kp, TL at TI = 0.100 s")
    _against_tight_layout(fig)


def test_a_legend_beside_its_axes_and_a_symlog_axis_are_laid_out_as_tight_layout_does():
    # cosim.fly_study's figure
    fig, (a1, a2) = figures.subplots(2, 1, figsize=(10, 7))
    t = np.linspace(0.0, 30.0, 1500)
    for level in (1, 2, 3):
        a1.plot(t, level * np.sin(t), label=f"level {level}, tracking pilot")
        a2.plot(t, 10.0 ** level * np.abs(np.sin(t)), label=f"level {level}, tracking pilot")
    a1.set_title("side-step: the fitted pilots on the nonlinear aircraft (solid tracking, dashed margin)")
    a1.set_xlabel("time (s)")
    a1.set_ylabel("phi change (deg)")
    a2.set_xlabel("time (s)")
    a2.set_ylabel("distance from the desired path (m)")
    a2.set_yscale("symlog", linthresh=1.0)
    figures.log_axes(a2)
    for ax in (a1, a2):
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="x-small")
    _against_tight_layout(fig)


def test_what_it_does_not_cover_is_laid_out_by_tight_layout():
    fig, ax = figures.subplots(figsize=(4, 3))
    ax.plot([0.0, 1.0], [1e6, 1e6 + 1.0])  # an offset text above the axis
    assert tight_margins(fig) is None
    fig2, ax2 = figures.subplots(figsize=(4, 3))
    ax2.plot([0, 1], [0, 1], label="a")
    ax2.set_ylabel("y (deg$^2$)")  # math text
    assert tight_margins(fig2) is None
    fig3, _ = figures.subplots(2, 2, figsize=(4, 3))  # rows and columns
    assert tight_margins(fig3) is None
    fig4, _ = figures.subplots(1, 2, figsize=(4, 3))
    fig4.text(0.5, 0.5, "a note")  # text of the figure's own (a suptitle aside)
    assert tight_margins(fig4) is None
    layout(fig2)  # tight_layout's own
    fig2.canvas.draw()
    assert matplotlib.rcParams["figure.subplot.left"] != fig2.subplotpars.left
    assert ax2.yaxis.label.get_window_extent().x0 >= 0


def _command(amplitude):
    # cosim.study_figures.command_figure's figure
    fig, ax = figures.subplots(figsize=(8, 4), dpi=100)
    t = np.linspace(0.0, 30.0, 3001)
    for level in (1, 2, 3):
        ax.plot(t, amplitude * level * np.sin(t / 5.0), label=f"level {level}")
    ax.set_title("side-step: roll attitude command (inverse simulation)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("attitude change (deg)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def _parameters(scale):
    # cosim.study_figures.parameters_figure's: a row of four axes under a title of the figure
    fig, axes = figures.subplots(1, 4, figsize=(14, 3.8), dpi=100)
    for j, (ax, label) in enumerate(zip(axes, ("Kp (-)", "TL (s)", "TI (s)", "cost J (deg^2)"))):
        for i in range(3):
            ax.plot([1, 2, 3], np.array([1.0, 2.0, 3.0]) * (i + 1) * scale ** j, "o-", color=f"C{i}", label=f"m{i} (tracking)")
        ax.set_xlabel("level")
        ax.set_xticks([1, 2, 3])
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=6)
    axes[3].set_yscale("log")
    figures.log_axes(axes[3])
    fig.suptitle("solid: tracking-only estimate (published method); dashed: margin-constrained estimate", fontsize=9)
    return fig


@pytest.mark.parametrize("fig", [_command(1.0), _command(250.0), _parameters(10.0), _parameters(0.1)],
                         ids=["command", "command-wide-labels", "parameters", "parameters-small"])
def test_with_font_heights_the_margins_are_tight_layouts_to_the_last_digits(fig):
    ours = tight_margins(fig, font_heights=True)
    assert ours is not None
    fig.tight_layout()
    theirs = {k: getattr(fig.subplotpars, k) for k in ours}
    assert ours == pytest.approx(theirs, rel=1e-12, abs=1e-14)
    assert ("wspace" in ours) == (len(fig.axes) > 1)
    # measured as before matplotlib 3.11 (the case figures' layout): within WITHIN_PX
    before = tight_margins(fig)
    assert before != pytest.approx(theirs, rel=1e-12, abs=1e-14)
    w, h = fig.get_size_inches() * fig.dpi
    assert all(abs(before[k] - theirs[k]) * (w if k in ("left", "right") else h) <= WITHIN_PX for k in ("left", "right", "top", "bottom"))
