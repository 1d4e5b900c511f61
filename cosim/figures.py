"""Figures without pyplot: one home for how the package makes and saves a PNG.

pyplot keeps global state and costs about 0.3 s to import; a :class:`matplotlib.figure.Figure`
with the Agg canvas needs neither, and is safe in worker processes.

Drawing is a good part of a study case's CPU time (issue 11), so the figures here are made
the cheap way, with the same content:

- an axes title sits at a fixed height above the axes (``axes.titley`` = 1): matplotlib
  otherwise measures every tick label on each draw to see whether one sits on top;
- a log axis labels its decades as plain text (``10⁻¹``, not math text parsed in every
  figure) and has minor ticks (and grid lines) at 2 and 5 of each decade only
  (:func:`log_axes`): each tick is a handful of artists to make and lay out;
- a PNG is the drawn canvas without its (opaque) alpha channel, its rows unfiltered and
  compressed fast (zlib level 1, :func:`png_bytes`): the same pixels, a file about 15 % larger
  than matplotlib's (measured on a study's 60 figures), written in about a quarter of its time
  and a third of PIL's at level 1;
- a line with far more points than the picture has pixel columns is drawn from its extremes
  per column (:func:`thin`), which is what the raster shows;
- text is drawn by :mod:`cosim.textcache`'s renderer, which keeps what it laid out and rendered
  (a string's glyphs, a glyph's bitmap at a fraction of a pixel, text metrics) for the next
  figure the process draws: the same pixels, a label drawn again for a dictionary look-up;
- :func:`preload` readies matplotlib (fonts, text layout, the math text parser) in a process
  that forks workers, so that each does not pay it again; and it makes, ahead, the figures a
  study case draws (:data:`KINDS`: their figure, axes and a dozen ticks an axis, about a third
  of a figure's cost), which each forked case then takes (:func:`figure`) instead of making
  its own; a figure saved is given back (:func:`release`), emptied (a landscape without its
  colorbar, which :func:`figure` makes again beside the axes kept), for the next case the same
  worker process runs.
"""

from __future__ import annotations

import os
import struct
import weakref
import zlib
from pathlib import Path

import numpy as np

__all__ = ["subplots", "figure", "save_png", "thin", "png_bytes", "log_axes", "power_label", "release", "discard", "preload", "make_ahead", "KINDS", "THIN_COLUMNS"]

# matplotlib settings of every figure made here (see the module docstring)
_RC = {"axes.titley": 1.0}

THIN_COLUMNS = 1000
"""Columns :func:`thin` keeps extremes of: above the pixel width of the package's widest axes
(about 700 px at 110 dpi), so that a thinned line rasterises as the full one."""


def subplots(nrows=1, ncols=1, dpi=110, **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots``, on a non-interactive Agg canvas.

    ``figsize`` (inches) and ``dpi`` (the PNG's, :func:`save_png`) go to the figure,
    everything else to ``Figure.subplots``. A figure laid out (``tight_layout``) at the dpi it
    is drawn at measures its text once: the measures are kept per resolution.
    """
    import matplotlib
    from cosim.textcache import CachedCanvasAgg as FigureCanvasAgg
    from matplotlib.figure import Figure

    with matplotlib.rc_context(_RC):  # read when an axes is made
        fig = Figure(figsize=kwargs.pop("figsize", None), dpi=dpi)
        FigureCanvasAgg(fig)
        return fig, fig.subplots(nrows, ncols, **kwargs)


#: The figures a study case draws, by name: :func:`subplots`' arguments, ``colorbar`` (an axes
#: beside the last one, where ``Figure.colorbar(ax=...)`` would put it) and how many a case
#: draws (:func:`preload` makes that many ahead).
KINDS = {
    "comparison": dict(args=dict(nrows=2, ncols=1, figsize=(8, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]}),
                       count=2),  # the tracking and the margin estimate
    "bode": dict(args=dict(nrows=2, ncols=1, figsize=(7, 6), dpi=100, sharex=True), count=1),
    "inverse": dict(args=dict(nrows=2, ncols=1, figsize=(8, 6), sharex=True), count=1),
    "landscape": dict(args=dict(figsize=(7, 5.5)), colorbar=True, count=1),
}

#: Ticks made ahead on each axis of a figure made by :func:`preload` (an axis draws about 6-10).
_READY_TICKS = 12

_POOL = {}
_MADE = weakref.WeakKeyDictionary()  # a figure of figure(): its kind and what figure() gave, for release()


def _make(kind):
    spec = KINDS[kind]
    fig, axes = subplots(**spec["args"])
    if not spec.get("colorbar"):
        return fig, axes
    return _with_colorbar_axes(fig, axes)


def _with_colorbar_axes(fig, axes):
    from matplotlib.colorbar import make_axes_gridspec

    # what Figure.colorbar(mappable, ax=axes) does to make its axes (matplotlib 3.10)
    cax, colorbar_kw = make_axes_gridspec(axes)
    fig.sca(axes)
    cax.grid(visible=False, which="both", axis="both")
    return fig, axes, cax, colorbar_kw


def figure(kind):
    """A new figure of :data:`KINDS` ``kind``: one :func:`preload` made or :func:`release`
    gave back, or a fresh one alike.

    Returns
    -------
    tuple
        ``(figure, axes)`` as :func:`subplots` returns them; with a colorbar,
        ``(figure, axes, colorbar_axes, colorbar_kwargs)``, the last two for
        ``figure.colorbar(mappable, cax=colorbar_axes, **colorbar_kwargs)``.
    """
    ready = _POOL.get(kind)
    made = ready.pop() if ready else _make(kind)
    if KINDS[kind].get("colorbar") and len(made) == 2:  # given back without its colorbar axes
        made = _with_colorbar_axes(*made)
    _MADE[made[0]] = (kind, made)
    return made


def release(fig):
    """Give back a figure of :func:`figure` once it is saved: its axes are emptied (every
    line, collection, patch, text and legend removed, titles and axis labels blank, the
    colour cycle, the autoscaling and the margins from the start) and the next :func:`figure` of its kind
    in this process draws on it, its axes, ticks and renderer already made. Of a kind with a
    colorbar, the colorbar goes, with its axes (``Colorbar.remove`` gives the main axes back
    their cell), and :func:`figure` makes new colorbar axes beside the axes kept. A figure not
    of :func:`figure` is not kept."""
    kind, made = _MADE.pop(fig, (None, None))
    if kind is None:
        return
    if KINDS[kind].get("colorbar"):
        for ax in made[1:2]:
            for mappable in [*ax.collections, *ax.images]:
                if getattr(mappable, "colorbar", None) is not None:
                    mappable.colorbar.remove()
        if fig.axes != [made[1]]:  # something else beside the axes: not kept
            return
        made = made[:2]
    for ax in fig.axes:
        for group in ("lines", "collections", "patches", "texts", "images", "artists", "tables"):
            for artist in list(getattr(ax, group)):  # read again: a contour set takes its labels with it
                artist.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        for loc in ("center", "left", "right"):
            ax.set_title("", loc=loc)
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.set_prop_cycle(None)
        ax.relim()
        ax.set_autoscale_on(True)
    # the margins a new figure has: a layout starts from them (cosim.figlayout measures there)
    import matplotlib

    fig.subplots_adjust(**{k: matplotlib.rcParams[f"figure.subplot.{k}"]
                           for k in ("left", "right", "bottom", "top", "wspace", "hspace")})
    _POOL.setdefault(kind, []).append(made)


def discard():
    """Forget the figures kept for :func:`figure` (made ahead or given back)."""
    _POOL.clear()


def save_png(fig, path, dpi=None):
    """Draw ``fig`` at ``dpi`` (default: the figure's, :func:`subplots`) and save it as a PNG
    to ``path`` (a temporary file, then an atomic rename).

    The pixels are those of ``fig.savefig(path, dpi=dpi)`` (a figure's background is opaque);
    the file holds them as RGB (:func:`png_bytes`).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    _write_png(fig, tmp, dpi)
    os.replace(tmp, path)


def _write_png(fig, file, dpi=None):
    dpi = fig.get_dpi() if dpi is None else dpi
    if dpi != fig.get_dpi():
        fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    width, height = canvas.get_width_height()
    rgba = np.asarray(canvas.buffer_rgba()).reshape(height, width, 4)
    data = png_bytes(rgba[..., :3], dpi)
    if hasattr(file, "write"):
        file.write(data)
    else:
        Path(file).write_bytes(data)


def _chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png_bytes(rgb, dpi):
    """A PNG file (bytes) of the image ``rgb`` (height, width, 3; uint8) at ``dpi``.

    Each row is stored unfiltered (PNG filter type 0) and the whole compressed by zlib at level
    1: a drawn figure's rows are long runs of one colour, which zlib finds as well without the
    per-row filter search PIL makes (measured on a study's 60 figures: a third of PIL's time at
    level 1, 4 ms a figure, for a file 5 % larger). The pixels are those given, as any PNG reader reads them (PNG specification,
    ISO/IEC 15948: IHDR, pHYs in pixels per metre, IDAT, IEND).

    Examples
    --------
    >>> import io
    >>> from PIL import Image
    >>> rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    >>> back = Image.open(io.BytesIO(png_bytes(rgb, 110)))
    >>> bool(np.array_equal(np.asarray(back), rgb)), back.mode, round(back.info["dpi"][0])
    (True, 'RGB', 110)
    """
    rgb = np.asarray(rgb, dtype=np.uint8)
    height, width = rgb.shape[:2]
    rows = np.zeros((height, 1 + 3 * width), dtype=np.uint8)  # the leading 0 of a row: no filter
    rows[:, 1:] = rgb.reshape(height, 3 * width)
    per_metre = int(dpi / 0.0254 + 0.5)
    return b"".join([
        b"\x89PNG\r\n\x1a\n",
        _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)),  # 8-bit RGB
        _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
        _chunk(b"IDAT", zlib.compress(rows.data, 1)),
        _chunk(b"IEND", b""),
    ])


def log_axes(*axes):
    """The log (and symlog) x and y axes of ``axes`` made cheap to draw, with the same grid and labels:
    major labels ``10⁻¹``, ``10⁰``, ``10¹`` as plain text with superscript digits (matplotlib
    writes them as math text, parsed again for every figure), and, on an axis that spans a
    decade or more, minor ticks (and grid lines) at 2 and 5 of each decade instead of at 2 to 9
    (each tick is a handful of artists to make and lay out). Call it after the data are
    plotted."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for ax in axes:
        for axis, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            scale = axis.get_scale()
            if scale not in ("log", "symlog"):
                continue
            axis.set_major_formatter(FuncFormatter(power_label))
            low, high = sorted(limits)
            if scale == "log" and low > 0 and high / low >= 10.0:
                axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
                axis.set_minor_formatter(NullFormatter())


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def power_label(value, pos=None):
    """A tick label: ``10`` with a superscript exponent for a power of ten (``10⁻²``), else
    the number (``%g``), negative ones with matplotlib's minus sign (U+2212); ``pos`` (unused)
    is the tick's index, for matplotlib's FuncFormatter.

    Examples
    --------
    >>> power_label(0.01), power_label(1.0), power_label(100.0), power_label(-10.0), power_label(0.0), power_label(3.0)
    ('10⁻²', '10⁰', '10²', '−10¹', '0', '3')
    """
    sign = "\u2212" if value < 0 else ""  # matplotlib's minus sign
    if value == 0 or not np.isfinite(value):
        return f"{value:g}"
    exponent = round(float(np.log10(abs(value))))
    if not np.isclose(abs(value), 10.0 ** exponent, rtol=1e-9):
        return sign + f"{abs(value):g}"
    return sign + "10" + str(exponent).translate(_SUPERSCRIPT)


def thin(x, y, columns=THIN_COLUMNS):
    """The points of a line that show at ``columns`` columns: ``(x, y)`` unchanged when short,
    else, in each of ``columns`` runs of consecutive points, the first, the lowest, the
    highest and the last, in their order (the M4 reduction: the line rasterises the same when
    a run spans no more than a pixel column).

    Parameters
    ----------
    x, y : array_like
        The line's points, ``x`` evenly spaced in the plotted coordinate (time, or the log of
        a logarithmic frequency grid) so that runs of equal length are equal widths.
    columns : int
        How many runs.

    Returns
    -------
    x, y : numpy.ndarray
        At most ``4 * columns`` points, among them every run's extremes (so the global ones,
        and the first and last point).

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> tx, ty = thin(t, np.sin(t), columns=100)
    >>> len(tx) <= 400, float(ty.max()) == float(np.sin(t).max()), (tx[0], tx[-1]) == (t[0], t[-1])
    (True, True, True)
    """
    x, y = np.asarray(x), np.asarray(y)
    n = len(y)
    if n <= 4 * columns:
        return x, y
    run = -(-n // columns)  # points a run (the last run may be shorter)
    runs = -(-n // run)
    # the last run padded with the last point: its index is the one kept then
    grid = np.concatenate([y, np.repeat(y[-1:], runs * run - n)]).reshape(runs, run)
    first = np.arange(runs) * run
    # argmin/argmax pick a NaN when a run has one: the gap in the line stays
    keep = np.concatenate([first, first + grid.argmin(axis=1), first + grid.argmax(axis=1), first + run - 1])
    keep = np.unique(np.minimum(keep, n - 1))
    return x[keep], y[keep]


def preload():
    """Import matplotlib's figure and ready what its first figure in a process otherwise
    readies (font lookup and loading, text layout, the math text parser, PNG writing), and make
    the figures of :data:`KINDS` ahead (:func:`figure`), for a process that then forks workers
    which draw (:func:`cosim.study.preload`)."""
    import io

    # one small figure: the font files, their lookup and the PNG writer are shared by every size
    fig, (a1, a2) = subplots(2, 1, figsize=(2, 2))
    a1.semilogx([0.1, 10.0], [0.0, 1.0], label="x")
    a1.set_title("title")
    a1.legend(loc="best", fontsize="small")
    a2.set_xlabel("x (s)")
    a2.set_ylabel("y (deg$^2$)")
    log_axes(a1)
    _write_png(fig, io.BytesIO())
    make_ahead()


def make_ahead():
    """Make the figures of :data:`KINDS` a case draws, for :func:`figure` to hand out: as many
    of each as a case draws, each axis with a dozen ticks made (those an axis draws)."""
    for kind, spec in KINDS.items():
        ready = _POOL.setdefault(kind, [])
        while len(ready) < spec["count"]:
            made = _make(kind)
            for ax in made[0].axes:
                ax.xaxis.get_major_ticks(_READY_TICKS)
                ax.yaxis.get_major_ticks(_READY_TICKS)
            ready.append(made)
