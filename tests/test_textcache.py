"""cosim.textcache: text drawn from the layouts and bitmaps kept is matplotlib's, pixel for pixel."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg, get_hinting_flag
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties, fontManager, get_font
from matplotlib.ft2font import RenderMode

from cosim import textcache
from cosim.textcache import CachedCanvasAgg


def _figure(shift=0.0):
    """A figure with the text a study draws: tick labels, a rotated axis label, a title, a legend
    (small), a superscript decade label, math text, text not anti-aliased, a rotated note; its
    text moved by ``shift`` (inches) so that glyphs fall on other fractions of a pixel."""
    fig = Figure(figsize=(4.0 + shift, 3.0), dpi=110)
    ax = fig.add_axes((0.18 + shift / 10, 0.15, 0.7, 0.7))
    ax.plot([0.013, 0.5, 7.0], [0.0, 1.0, 0.25], label="level 2 (tracking)")
    ax.set_xscale("log")
    ax.set_title("side-step: roll attitude command")
    ax.set_xlabel("\u03c9 (rad/s)  10\u207b\u00b9")
    ax.set_ylabel("cost J (deg$^2$)")
    ax.legend(fontsize="small", loc="best")
    ax.text(0.02, 0.5, "aliased 0.5", antialiased=False)
    ax.text(0.1, 0.2, "tilted \u2212123", rotation=33.0)
    return fig


def _pixels(fig, canvas):
    canvas(fig)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


@pytest.mark.parametrize("shift", [0.0, pytest.param(0.013, marks=pytest.mark.slow), pytest.param(0.37, marks=pytest.mark.slow)])
def test_cached_text_is_matplotlibs_pixels(shift):
    textcache.clear()
    first = _figure(0.21)  # fills the caches at other positions
    _pixels(first, CachedCanvasAgg)
    expected = _pixels(_figure(shift), FigureCanvasAgg)
    assert np.array_equal(_pixels(_figure(shift), CachedCanvasAgg), expected)
    assert textcache.STATS["layout_hits"] > 0 and textcache.STATS["glyph_hits"] > 0
    misses = (textcache.STATS["layout_misses"], textcache.STATS["glyph_misses"])
    # drawn again: every layout and bitmap from the caches
    assert np.array_equal(_pixels(_figure(shift), CachedCanvasAgg), expected)
    assert (textcache.STATS["layout_misses"], textcache.STATS["glyph_misses"]) == misses


def test_a_wrong_bitmap_kept_shows():
    """The comparison above sees a bitmap kept with the wrong offset: the test can fail."""
    textcache.clear()
    expected = _pixels(_figure(), FigureCanvasAgg)
    _pixels(_figure(), CachedCanvasAgg)
    for key, (buffer, left, top) in list(textcache._GLYPHS.items()):
        textcache._GLYPHS[key] = (buffer, left + 1, top)  # one pixel off
    assert not np.array_equal(_pixels(_figure(), CachedCanvasAgg), expected)
    textcache.clear()
    assert np.array_equal(_pixels(_figure(), CachedCanvasAgg), expected)


def test_a_glyph_moved_by_whole_pixels_renders_the_same_bitmap_moved():
    """What the bitmap cache rests on: FreeType's bitmap of a glyph at a 26.6 position is the one
    at the position's fraction of a pixel, moved by its whole pixels (rotated glyphs too)."""
    font = get_font(fontManager._find_fonts_by_props(FontProperties(size=10)))
    flags = get_hinting_flag()
    rng = np.random.default_rng(7)
    for angle in (0.0, 90.0, 33.0):
        c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        matrix = (0x10000 * np.array([[c, -s], [s, c]])).round().astype(int)
        for glyph in (font.get_char_index(ord(ch)) for ch in "0g\u2212W"):
            for px, py in rng.integers(0, 64 * 800, size=(6, 2)):
                font.set_size(10, 110)
                font._set_transform(matrix, [int(px), int(py)])
                whole = font._render_glyph(glyph, flags, RenderMode.NORMAL)
                at_whole = (np.array(whole.buffer), whole.left, whole.top)
                font._set_transform(matrix, [int(px) % 64, int(py) % 64])
                part = font._render_glyph(glyph, flags, RenderMode.NORMAL)
                assert np.array_equal(np.array(part.buffer), at_whole[0])
                assert (part.left + px // 64, part.top + py // 64) == at_whole[1:]


def test_the_bitmaps_kept_are_bounded(monkeypatch):
    textcache.clear()
    expected = _pixels(_figure(), FigureCanvasAgg)
    monkeypatch.setattr(textcache, "MAX_GLYPHS", 10)
    assert np.array_equal(_pixels(_figure(), CachedCanvasAgg), expected)
    assert 0 < len(textcache._GLYPHS) <= 10 < textcache.STATS["glyph_misses"]


def test_a_forked_child_opens_fonts_of_its_own():
    """A child sharing its parent's open font file would share its file offset (glyphs are read
    as drawn): after a fork the fonts are opened again, and the child draws the same pixels."""
    import os

    expected = _pixels(_figure(), CachedCanvasAgg)
    paths = fontManager._find_fonts_by_props(FontProperties(size=10))
    parent = get_font(paths)  # held: a new font cannot take its place
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        same = np.array_equal(_pixels(_figure(), CachedCanvasAgg), expected)
        os.write(write, b"%d %d" % (get_font(paths) is not parent, same))
        os._exit(0)
    os.close(write)
    with os.fdopen(read, "rb") as f:
        said = f.read()
    os.waitpid(pid, 0)
    assert said == b"1 1"
