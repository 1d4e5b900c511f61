"""Subplot margins like ``Figure.tight_layout``'s, from text metrics alone (issue 11).

``tight_layout`` finds the margins by laying out every tick, tick label and axis label of the
figure (the ``Tick`` artists, their text, their bounding boxes), which the draw that follows
does again: about a third of a study figure's drawing time. The margins depend only on how far
the text sticks out of each axes, and that is known from the tick labels' strings and a few
font metrics: the strings come from each axis' locator and formatter (what the draw will
label), their sizes from the renderer's text metrics (kept per string, size and resolution, so
a process measures ``0.5`` once). :func:`tight_margins` adds them up the way ``tight_layout``
does (matplotlib 3.10, ``_tight_layout._auto_adjust_subplotpars``: a pad of 1.08 font sizes
round the figure and between rows and columns) for the figures made here: axes stacked in one
column, each row one axes or one axes and its colorbar, or one row of axes; a legend inside or
beside its axes; a title of the figure's own (``suptitle``). Anything else (an offset text,
labelled minor ticks, math text, a several-line label, other text of the figure's own,
another arrangement) is laid out by ``tight_layout`` itself.

Text is measured one of two ways. With ``font_heights`` (matplotlib 3.11's measure: a line is
at least as high and deep as its font's ascent and descent, a y tick label is centred on half
its ascent) the margins are ``tight_layout``'s to the last digits or so (the study's command
and parameters figures, whose pixels are then those ``tight_layout`` gives). Without it, as
before 3.11 (at least as high and deep as ``lp``, every label centred on its tick): within 3
pixels of them, the measure the case figures were laid out with, kept so that their pixels stay
what they were (the next change of their pixels can take the other measure).
"""

from __future__ import annotations

import numpy as np

__all__ = ["tight_margins", "layout", "PAD"]

#: The pad round the figure and between rows, in font sizes (``tight_layout``'s default).
PAD = 1.08

_METRICS = {}


class _Unsupported(Exception):
    """The figure needs ``tight_layout`` itself."""


def _kept(renderer, text, points, kind, measure):
    """``measure(renderer, text, FontProperties of points)`` kept per string, size, resolution
    and ``kind`` of measure; plain one-line text only."""
    if "$" in text or "\n" in text:
        raise _Unsupported(text)
    key = (text, points, renderer.dpi, kind)
    hit = _METRICS.get(key)
    if hit is None:
        from matplotlib.font_manager import FontProperties

        hit = _METRICS[key] = measure(renderer, text, FontProperties(size=points))
    return hit


def _size(renderer, text, points):
    """``(width, height, descent)`` (pixels) of one line of plain ``text`` at ``points``, as
    ``Text.get_window_extent`` measured it before matplotlib 3.11 (a line at least as high and
    deep as ``lp``): within a pixel of 3.11's, and what the case figures are laid out with (their
    pixels stay those they were)."""
    def measure(renderer, text, prop):
        w, h, d = renderer.get_text_width_height_descent(text, prop, ismath=False)
        _, lp_h, lp_d = renderer.get_text_width_height_descent("lp", prop, ismath=False)
        return w, max(h, lp_h), max(d, lp_d)

    return _kept(renderer, text, points, "lp", measure)


def _font_size(renderer, text, points):
    """``(width, height, descent)`` (pixels) of one line of plain ``text`` at ``points`` as
    ``Text.get_window_extent`` measures it (matplotlib 3.11, ``Text._get_layout``): the line at
    least as high and deep as the font's ascent and descent (:func:`cosim.textcache.font_height_metrics`)."""
    def measure(renderer, text, prop):
        from cosim.textcache import font_height_metrics

        w, h, d = renderer.get_text_width_height_descent(text, prop, ismath=False)
        ascent, descent, _ = font_height_metrics(prop, renderer.dpi)
        if ascent is None:
            raise _Unsupported("a font without its height metrics")
        a, d = max(h - d, ascent), max(d, descent)
        return w, a + d, d

    return _kept(renderer, text, points, "font", measure)


def _points(name):
    from matplotlib import rcParams
    from matplotlib.font_manager import FontProperties

    return FontProperties(size=rcParams[name]).get_size_in_points()


def _tick_labels(axis):
    """The major tick labels the draw will show, with their positions along the axes (0-1)."""
    from matplotlib.ticker import NullFormatter, NullLocator

    if not isinstance(axis.get_minor_formatter(), NullFormatter) and \
            not isinstance(axis.get_minor_locator(), NullLocator):
        raise _Unsupported("labelled minor ticks")
    low, high = sorted(axis.get_view_interval())
    locs = np.asarray(axis.get_major_locator()(), dtype=float)
    formatter = axis.get_major_formatter()
    labels = formatter.format_ticks(locs)  # all of them, as the draw formats them
    if formatter.get_offset():
        raise _Unsupported("offset text")
    t = axis.get_transform()
    tl, th = t.transform([low, high])
    tlocs = t.transform(locs)
    slack = 1e-10 * abs(th - tl)  # the draw's test (transforms._interval_contains_close)
    return [(s, (p - tl) / (th - tl)) for s, p in zip(labels, tlocs) if s and tl - slack <= p <= th + slack]


def _overhang(ax, renderer, px_per_pt, size=_size):
    """How far (pixels) the axes ``ax`` and its text reach beyond its cell of the grid on the
    left, right, bottom and top (negative: short of it, a colorbar narrowed to its aspect)."""
    from matplotlib import rcParams

    fig = ax.get_figure(root=True)
    cell = ax.get_position(original=True).transformed(fig.transFigure)
    ax.apply_aspect()  # what the draw does first
    box = ax.get_position(original=False).transformed(fig.transFigure)
    short = {"left": box.x0 - cell.x0, "right": cell.x1 - box.x1, "bottom": box.y0 - cell.y0, "top": cell.y1 - box.y1}
    reach = dict.fromkeys(short, 0.0)  # of the text, beyond the box
    for name, axis, along, ends in (("x", ax.xaxis, box.width, ("left", "right")),
                                    ("y", ax.yaxis, box.height, ("bottom", "top"))):
        params = axis.get_tick_params(which="major")
        sides = {"x": (("bottom", "labelbottom"), ("top", "labeltop")),
                 "y": (("left", "labelleft"), ("right", "labelright"))}[name]
        shown = [side for side, key in sides if params.get(key, side in ("bottom", "left"))]
        if len(shown) > 1:
            raise _Unsupported("tick labels on both sides")
        out_dir = params.get("direction", rcParams[f"{name}tick.direction"]) in ("out", "inout")
        tick = params.get("size", rcParams[f"{name}tick.major.size"]) * px_per_pt if out_dir else 0.0
        for side, _ in sides:  # the tick marks outside the spines (a spine's extent has them)
            if params.get(side, side in ("bottom", "left")):
                reach[side] = max(reach[side], tick)
        points = params.get("labelsize") or _points(f"{name}tick.labelsize")
        if isinstance(points, str):
            raise _Unsupported("a named tick label size")
        across = 0.0
        if shown:
            labels = _tick_labels(axis)
            sizes = [size(renderer, s, points) for s, _ in labels]
            if sizes:
                across = tick + params.get("pad", rcParams[f"{name}tick.major.pad"]) * px_per_pt + max(
                    w if name == "y" else h for w, h, _ in sizes)
                # the first and last labels, centred on their ticks, may pass the box's ends
                for (_, frac), (w, h, d) in ((labels[0], sizes[0]), (labels[-1], sizes[-1])):
                    low = high = (w if name == "x" else h) / 2.0
                    if name == "y" and size is _font_size and rcParams["ytick.alignment"] == "center_baseline":
                        # centred on half the ascent (Text._get_layout): the descent hangs below
                        high = (h - d) / 2.0
                        low = high + d
                    reach[ends[0]] = max(reach[ends[0]], low - frac * along)
                    reach[ends[1]] = max(reach[ends[1]], high - (1.0 - frac) * along)
        label = axis.get_label()
        if label.get_text():
            side = axis.get_label_position()
            if shown and side != shown[0]:
                raise _Unsupported("an axis label away from its tick labels")
            # its height only: tight_layout leaves an axis label's (and a title's) length out
            across += rcParams["axes.labelpad"] * px_per_pt + size(renderer, label.get_text(),
                                                                   label.get_fontsize())[1]
            shown = [side]
        if shown:
            reach[shown[0]] = max(reach[shown[0]], across)
    legend = ax.get_legend()
    if legend is not None and legend.get_bbox_to_anchor() is not ax.bbox:
        # placed by bbox_to_anchor (beside the axes, say): where it is drawn, measured
        extent = legend.get_window_extent(renderer)
        for side, far in (("left", box.x0 - extent.x0), ("right", extent.x1 - box.x1),
                          ("bottom", box.y0 - extent.y0), ("top", extent.y1 - box.y1)):
            reach[side] = max(reach[side], far)
    titles = [ax.get_title(loc) for loc in ("center", "left", "right")]
    if any(titles):
        # on its baseline, titlepad above the axes: its descent hangs into the pad
        sizes = [size(renderer, s, ax.title.get_fontsize()) for s in titles if s]
        reach["top"] = max(reach["top"], rcParams["axes.titlepad"] * px_per_pt + max(h - d for _, h, d in sizes))
    return {k: reach[k] - short[k] for k in short}


def tight_margins(fig, font_heights=False):
    """The ``subplots_adjust`` arguments ``tight_layout`` would set on ``fig`` (see the module);
    None when the figure is not one of the kinds this computes.

    ``font_heights``: text measured as matplotlib 3.11 does (:func:`_font_size`), which gives
    ``tight_layout``'s margins to a few units in the last place; else as before 3.11 (within a
    pixel of them), as the case figures are laid out."""
    from matplotlib import rcParams

    try:
        return _margins(fig, rcParams, _font_size if font_heights else _size)
    except _Unsupported:
        return None


def _grid(fig):
    """The figure's axes by cell ``(row, column)`` of its one grid, and the grid: one column of
    rows (a row one axes, or one and its colorbar) or one row of axes, one in each column."""
    cells = {}
    grid = None
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        if spec is None or not ax.get_visible():
            raise _Unsupported("an axes outside a grid")
        top = spec.get_topmost_subplotspec()
        if grid is None:
            grid = top.get_gridspec()
        if top.get_gridspec() is not grid:
            raise _Unsupported("not one grid")
        if len(top.rowspan) != 1 or len(top.colspan) != 1:
            raise _Unsupported("an axes over several cells")
        cells.setdefault((top.rowspan.start, top.colspan.start), []).append(ax)
    if grid is None or len(cells) != grid.nrows * grid.ncols:
        raise _Unsupported("an empty cell")
    if grid.ncols > 1 and (grid.nrows > 1 or any(len(axes) > 1 for axes in cells.values())):
        raise _Unsupported("not one column of axes, nor one row")
    return cells, grid


def _margins(fig, rcParams, size):
    suptitle = fig._suptitle if fig.get_suptitle() else None  # house: allow matplotlib-suptitle
    if fig.legends or [t for t in fig.texts if t is not suptitle] or fig.get_supxlabel() or fig.get_supylabel():
        raise _Unsupported("text of the figure's own")
    renderer = fig.canvas.get_renderer()
    px_per_pt = fig.dpi / 72.0
    cells, grid = _grid(fig)
    width_px, height_px = fig.get_size_inches() * fig.dpi
    pad = PAD * rcParams["font.size"] * px_per_pt
    need = {}  # each cell's reach beyond it (pixels)
    for cell, axes in cells.items():
        axes = sorted(axes, key=lambda a: a.get_position().x0)
        hangs = [_overhang(ax, renderer, px_per_pt, size) for ax in axes]
        need[cell] = {"left": hangs[0]["left"], "right": hangs[-1]["right"],
                      "bottom": max(h["bottom"] for h in hangs), "top": max(h["top"] for h in hangs)}
    rows, cols = grid.nrows, grid.ncols
    left = (max(need[r, 0]["left"] for r in range(rows)) + pad) / width_px
    right = 1.0 - (max(need[r, cols - 1]["right"] for r in range(rows)) + pad) / width_px
    above = max(need[0, c]["top"] for c in range(cols)) + pad
    if suptitle is not None and suptitle.get_in_layout():
        # tight_layout: the title's height and a pad more at the top
        if suptitle.get_rotation() != 0:
            raise _Unsupported("a turned title")
        above += size(renderer, suptitle.get_text(), suptitle.get_fontsize())[1] + pad
    top = 1.0 - above / height_px
    bottom = (max(need[rows - 1, c]["bottom"] for c in range(cols)) + pad) / height_px
    out = {"left": left, "right": right, "top": top, "bottom": bottom}
    if rows > 1:
        gap = max(need[r, 0]["bottom"] + need[r + 1, 0]["top"] for r in range(rows - 1)) + pad
        mean_height = ((top - bottom) * height_px - (rows - 1) * gap) / rows
        if mean_height <= 0:
            raise _Unsupported("no room")
        out["hspace"] = gap / mean_height
    if cols > 1:
        gap = max(need[0, c]["right"] + need[0, c + 1]["left"] for c in range(cols - 1)) + pad
        mean_width = ((right - left) * width_px - (cols - 1) * gap) / cols
        if mean_width <= 0:
            raise _Unsupported("no room")
        out["wspace"] = gap / mean_width
    if not (0.0 < left < right < 1.0 and 0.0 < bottom < top < 1.0):
        raise _Unsupported("no room")
    return out


def layout(fig, font_heights=False):
    """Set ``fig``'s margins as ``tight_layout`` would (:func:`tight_margins`, ``font_heights``
    as there), or call ``tight_layout`` for a figure that function does not cover."""
    margins = tight_margins(fig, font_heights)
    if margins is None:
        fig.tight_layout()
    else:
        fig.subplots_adjust(**margins)
