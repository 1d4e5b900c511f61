"""An Agg renderer that draws text again from what it drew before, pixel for pixel (issue 11).

matplotlib's Agg renderer (3.11) draws a string by laying it out (``FT2Font._layout``: the
glyphs, their fonts and offsets) and then, for each glyph, rendering its bitmap with FreeType at
the glyph's position and compositing it (``draw_text_image``): about a third of a study figure's
drawing time, for tick labels, axis labels and legends that recur in every figure. The
renderer here keeps both:

- a string's layout, per font, size, resolution, string, hinting flags, font features and
  language (what ``_layout`` is given);
- a glyph's bitmap, per font, size, resolution, glyph, hinting flags, anti-aliasing, transform
  matrix and the position's fraction of a pixel (26.6 fixed point, modulo 64): FreeType renders
  an outline moved by whole pixels as the same bitmap moved by those pixels (the outline's
  points are 26.6 integers, moved exactly; the bitmap's origin is the outline's box floored to
  whole pixels), so the bitmap is drawn at the position's whole pixels, as matplotlib's own.

The renderer also keeps, across figures (matplotlib keeps them per renderer, and each new
figure has its own), a string's width, height and descent, and a font's ascent, descent and
line gap at a resolution, which ``Text._get_layout`` otherwise reads from the font's tables for
each text it lays out (it asks a renderer for them first, ``_get_font_height_metrics``; the
renderer's resolution is the figure's, as a canvas makes it). Every font is keyed by what
matplotlib's lookup of it reads: the FontProperties' values and the font settings. Anything
else (math text, TeX) is matplotlib's own drawing.
"""

from __future__ import annotations

import math
import os
import threading

import numpy as np
import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg, get_hinting_flag
from matplotlib.font_manager import fontManager, get_font
from matplotlib.ft2font import RenderMode

__all__ = ["CachedRendererAgg", "CachedCanvasAgg", "font_height_metrics", "clear", "STATS", "MAX_GLYPHS"]

_FONTS = {}  # font key: the font files matplotlib's lookup finds
_SIZES = {}  # (font key, dpi, string, hinting flags): width, height, descent
_HEIGHTS = {}  # (font key, dpi): the font's ascent, descent and line gap
_LAYOUTS = {}
_GLYPHS = {}
STATS = {"layout_hits": 0, "layout_misses": 0, "glyph_hits": 0, "glyph_misses": 0}

MAX_GLYPHS = 100_000
"""Bitmaps kept at most (a few hundred bytes each; a study's worker keeps a few thousand): past
it, those kept are forgotten and kept again as they are drawn."""

# what matplotlib's font lookup (FontManager.findfont, get_font) and text layout read of the settings
_RC_KEYS = ("font.family", "font.style", "font.variant", "font.weight", "font.stretch", "font.size",
            "font.serif", "font.sans-serif", "font.cursive", "font.fantasy", "font.monospace",
            "text.kerning_factor", "font.enable_last_resort", "text.hinting", "text.hinting_factor")


def clear():
    """Forget the layouts, metrics and bitmaps kept (for a test, or to free their memory)."""
    for kept in (_FONTS, _SIZES, _HEIGHTS, _LAYOUTS, _GLYPHS):
        kept.clear()
    for k in STATS:
        STATS[k] = 0


def _hashable(value):
    if value is None or isinstance(value, str):
        return value
    return tuple(tuple(v) if isinstance(v, (list, tuple)) else v for v in value)


def _font_key(prop):
    """A key of the font ``prop`` (a FontProperties) finds under the settings now, and the font
    files: ``FontProperties.__hash__``'s values (its family list as a tuple) and the settings."""
    rc = dict.__getitem__  # the stored value, without RcParams' checks
    key = (tuple(tuple(v) if isinstance(v, list) else v for v in prop.__dict__.values()),
           tuple(tuple(v) if isinstance(v, list) else v for v in (rc(matplotlib.rcParams, k) for k in _RC_KEYS)),
           threading.get_ident())  # as matplotlib's get_font: a thread's fonts are its own
    paths = _FONTS.get(key)
    if paths is None:
        paths = _FONTS[key] = fontManager._find_fonts_by_props(prop)  # house: allow matplotlib-glyphs
    return key, paths


def font_height_metrics(prop, dpi):
    """``(ascent, descent, line_gap)`` (pixels) of the font of ``prop`` (a FontProperties) at
    ``dpi``, as ``Text._get_layout`` (matplotlib 3.11) reads them from the font's OS/2 or hhea
    table (a line of text is at least that high and deep); ``(None, None, None)`` for a font
    with neither table. Kept per font and resolution."""
    key, paths = _font_key(prop)
    hit = _HEIGHTS.get((key, dpi))
    if hit is None:
        hit = (None, None, None)
        font = get_font(paths)
        for table_name, linegap_key, ascent_key, descent_key in (
                ("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
                ("hhea", "lineGap", "ascent", "descent")):
            table = font.get_sfnt_table(table_name)
            if table is None:
                continue
            fontsize = prop.get_size_in_points()
            units_per_em = font.get_sfnt_table("head")["unitsPerEm"]
            scale = 1 / units_per_em * fontsize * dpi / 72  # text.py's order of operations
            hit = (table[ascent_key] * scale, -table[descent_key] * scale, table[linegap_key] * scale)
            break
        _HEIGHTS[(key, dpi)] = hit
    return hit


class CachedRendererAgg(RendererAgg):
    """``RendererAgg`` whose text drawing and text metrics keep what they found (see the module)."""

    def get_text_width_height_descent(self, s, prop, ismath):
        if ismath is not False:
            return super().get_text_width_height_descent(s, prop, ismath)
        key = (_font_key(prop)[0], self.dpi, s, get_hinting_flag())
        hit = _SIZES.get(key)
        if hit is None:
            hit = _SIZES[key] = super().get_text_width_height_descent(s, prop, ismath)
        return hit

    def _get_font_height_metrics(self, prop):
        """What ``Text._get_layout`` (matplotlib 3.11) asks a renderer for first (else it reads
        the font's tables itself, for each text it lays out): :func:`font_height_metrics` at
        this renderer's resolution, the figure's."""
        return font_height_metrics(prop, self.dpi)

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        if ismath:
            return super().draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        flags = get_hinting_flag()
        features = mtext.get_fontfeatures() if mtext is not None else None
        language = mtext.get_language() if mtext is not None else None
        fkey, paths = _font_key(prop)
        size = prop.get_size_in_points()
        dpi = self.dpi
        key = (fkey, dpi, s, flags, _hashable(features), _hashable(language))
        items = _LAYOUTS.get(key)
        if items is None:
            STATS["layout_misses"] += 1
            font = get_font(paths)  # as RendererAgg._prepare_font
            font.clear()
            font.set_size(size, dpi)
            items = _LAYOUTS[key] = [(item.ft_object, item.glyph_index, item.x, item.y) for item in
                                     font._layout(s, flags=flags, features=features, language=language)]  # house: allow matplotlib-glyphs
        else:
            STATS["layout_hits"] += 1
        # as RendererAgg._draw_text_glyphs_and_boxes (no slant, no extension)
        cos = math.cos(math.radians(angle))
        sin = math.sin(math.radians(angle))
        matrix = (0x10000 * np.array([[cos, -sin], [sin, cos]]) @ [[1, 0], [0, 1]]).round().astype(int)
        mkey = tuple(matrix.ravel().tolist())
        antialiased = gc.get_antialiased()
        height = self.height
        draw = self._renderer.draw_text_image
        for ft_object, glyph, dx, dy in items:  # dy is upwards
            px = round(0x40 * (x + dx * cos - dy * sin))
            py = round(0x40 * (height - y + dx * sin + dy * cos))  # FreeType's y is upwards
            wx, fx = divmod(px, 0x40)
            wy, fy = divmod(py, 0x40)
            gkey = (fkey, ft_object.fname, dpi, glyph, flags, antialiased, mkey, fx, fy)  # fkey: its size
            hit = _GLYPHS.get(gkey)
            if hit is None:
                STATS["glyph_misses"] += 1
                if len(_GLYPHS) >= MAX_GLYPHS:
                    _GLYPHS.clear()
                ft_object.set_size(size, dpi)
                ft_object._set_transform(matrix, [fx, fy])  # house: allow matplotlib-glyphs
                bitmap = ft_object._render_glyph(glyph, flags, RenderMode.NORMAL if antialiased else RenderMode.MONO)  # house: allow matplotlib-glyphs
                buffer = np.array(bitmap.buffer, copy=True)
                if not antialiased:
                    buffer *= 0xff
                hit = _GLYPHS[gkey] = (buffer, bitmap.left, bitmap.top)
            else:
                STATS["glyph_hits"] += 1
            buffer, left, top = hit
            # draw_text_image's y is downwards & the bitmap's bottom side
            draw(buffer, left + wx, int(height) - (top + wy) + buffer.shape[0], 0, gc)


def _fonts_of_its_own():
    """In a forked child: forget the fonts open (matplotlib's, and the layouts here that name
    them), so that the child opens its own. An open FT2Font reads its glyphs from its file as
    they are drawn (seek, then read), and a forked child shares the file's offset with its parent:
    two processes drawing at once from one open font read each other's glyphs (FreeType then
    fails, "too many hints", or draws a wrong glyph). The bitmaps kept stay (they name their
    font by its file)."""
    from matplotlib import font_manager, mathtext

    _LAYOUTS.clear()
    font_manager._get_font.cache_clear()  # house: allow matplotlib-font-reopen
    mathtext.MathTextParser._parse_cached.cache_clear()  # its glyphs name their fonts too  # house: allow matplotlib-font-reopen


os.register_at_fork(after_in_child=_fonts_of_its_own)


class CachedCanvasAgg(FigureCanvasAgg):
    """``FigureCanvasAgg`` drawing with :class:`CachedRendererAgg`."""

    def get_renderer(self):
        w, h = self.get_width_height(physical=True)
        key = w, h, self.figure.dpi
        if self._lastKey != key:
            self.renderer = CachedRendererAgg(w, h, self.figure.dpi)
            self._lastKey = key
        return self.renderer
