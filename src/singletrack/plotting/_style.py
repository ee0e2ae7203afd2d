"""Shared figure style, and the legend and title rules of every figure.

The rule: a legend lies where no artist of the figure lies. `place_legends` is called by every
figure function before it returns: it lays the figure out, measures each legend's box against
the drawn data (`legend_overlaps`), moves a legend that covers data to a free corner of its
axes and, where there is none, outside the axes: right of the axes and their twins, or below
them for a wide legend. Then it wraps any title or text that would reach beyond the figure's
edge (`fit_texts`). `legend_overlaps` and `text_outside` are public so that a test can hold every
figure to both rules. `loop_text` words a result's loop for titles; `log_ticks` gives log axes one tick style;
`save_figure` writes a figure laid out by `place_legends` without laying it out again.
"""

from __future__ import annotations

import functools
import math
import weakref

import numpy as np

from ..control.resolve import loop_words

__all__ = ["style", "place_legends", "legend_overlaps", "text_outside", "fit_texts", "legend_outside", "loop_text",
           "log_ticks", "save_figure"]

#: the corners and edges tried, in this order, for a legend inside its axes
_INSIDE = ("upper right", "upper left", "lower left", "lower right", "center right", "center left",
           "upper center", "lower center")


def style():
    """Select the Agg backend when no display is set and apply readable defaults."""
    import os

    import matplotlib

    if not os.environ.get("DISPLAY"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "legend.fontsize": 10,
        "axes.grid": True, "grid.alpha": 0.3, "figure.constrained_layout.use": True,
        "savefig.dpi": 150,
    })
    return plt


def loop_text(loop) -> str:
    """The loop of a result in words, for a title: "open loop" or "closed loop with the config's
    controller (F = …, δ_U = … s)".

    ``loop`` is a [Loop.describe][singletrack.control.resolve.Loop.describe] dictionary (``loop``,
    ``gain``, ``delay``, ``saturation``, ``gain_source``) or None (nothing known: ""). Where it
    holds the command's own words, ``loop_text`` (the JSON of the CLI commands), those are used;
    else the words of [loop_words][singletrack.control.resolve.loop_words], the commands' own rule.
    """
    if not loop:
        return ""
    if loop.get("loop_text"):
        return str(loop["loop_text"])
    return loop_words(loop)


_SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _sup(n: int) -> str:
    """The integer ``n`` in superscript digits (no mathtext: tick labels stay cheap to draw)."""
    return str(n).translate(_SUP)


def log_ticks(axis):
    """Decade ticks, one style per axis: plain numbers (0.001 … 10000) when every decade in view is
    among them, else 10ⁿ throughout; minor ticks unlabelled, except 2 and 5 × 10ⁿ where the view
    spans less than two decades (and every one where it spans less than 0.7 of a decade); a view
    of less than 0.3 of a decade gets evenly spaced plain ticks.

    The locators give only the ticks in view (matplotlib's `LogLocator` adds a decade on either
    side, which the axis then hides: a third of the minor ticks of a four-decade axis), and the
    formatters read the view once per set of ticks: the layout measures the tick labels many
    times, so this is most of the cost of a log axis.
    """
    from matplotlib.ticker import MaxNLocator, NullFormatter, ScalarFormatter

    lo, hi = sorted(axis.get_view_interval())
    if lo > 0 and np.log10(hi / lo) < 0.3:   # a sliver of a decade: evenly spaced plain ticks
        axis.set_major_locator(MaxNLocator(5))
        axis.set_major_formatter(ScalarFormatter())
        axis.set_minor_formatter(NullFormatter())
        return
    locator, formatter = _log_tick_types()
    axis.set_major_locator(locator(base=10.0, numticks=12))
    axis.set_major_formatter(formatter(minor=False))
    axis.set_minor_locator(locator(base=10.0, subs=np.arange(2.0, 10.0), numticks=12))
    axis.set_minor_formatter(formatter(minor=True))


@functools.cache
def _log_tick_types():
    """The locator and formatter classes of `log_ticks` (built on first use: matplotlib loads late)."""
    from matplotlib.ticker import Formatter, LogLocator

    class InViewLogLocator(LogLocator):
        """`LogLocator`'s ticks, less those outside the view (which the axis would not draw)."""

        def __call__(self):
            ticks = super().__call__()
            lo, hi = sorted(self.axis.get_view_interval())
            if not (lo > 0 and math.isfinite(hi)):
                return ticks
            # the axis draws a tick within 1e-10 of the view's width (log space) of its ends: keep a margin above that
            a, b = math.log10(lo) - 1e-6, math.log10(hi) + 1e-6
            return np.asarray([t for t in ticks if t > 0 and a <= math.log10(t) <= b], dtype=float)

    class DecadeFormatter(Formatter):
        """The labels of `log_ticks`: major ticks (``minor=False``) or minor ticks."""

        def __init__(self, minor: bool):
            self.minor = minor

        def _view(self):
            """(plain, decades in view) of the axis' current view."""
            lo, hi = sorted(self.axis.get_view_interval())
            plain = lo > 0 and lo >= 0.99e-3 and hi <= 1.01e4
            return plain, (math.log10(hi / lo) if lo > 0 else math.inf)

        def _text(self, v, plain, span) -> str:
            if v <= 0:
                return ""
            if not self.minor:
                return f"{v:g}" if plain else "10" + _sup(int(round(math.log10(v))))
            if span >= 2.0:
                return ""
            e = math.floor(math.log10(v) + 1e-9)
            m = v / 10.0 ** e
            keep = range(2, 10) if span < 0.7 else (2, 5)   # a narrow view: every minor tick
            if round(m) not in keep or abs(m - round(m)) > 1e-6:
                return ""
            return f"{v:g}" if plain else f"{round(m)}·10" + _sup(e)

        def __call__(self, x, pos=None):
            return self._text(x, *self._view())

        def format_ticks(self, values):
            view = self._view()
            return [self._text(v, *view) for v in values]

    return InViewLogLocator, DecadeFormatter


def save_figure(fig, path, dpi=None):
    """Write ``fig`` to ``path`` as ``fig.savefig(path, dpi=dpi)`` does, without drawing it again
    where it was drawn for `place_legends` at the file's resolution.

    ``savefig`` lays a figure with a layout engine out and draws it twice (a draw to lay out, then
    the rendering). `place_legends` has drawn the figure already, laid out, to measure its
    legends: on matplotlib's Agg canvas that draw rendered the pixels. Where nothing changed since
    (the figure is not stale and was not drawn again), the resolution is the figure's own and the
    file is a PNG under the default ``savefig`` colours, those pixels are the file's and are
    written as ``savefig`` writes them (same bytes). Where only the pixels are missing (another
    canvas, or a draw without rendering since), the layout is kept and the figure drawn once.
    Otherwise this is ``fig.savefig(path, dpi=dpi)``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or path-like
    dpi : float, optional
        The file's resolution (default: :rc:`savefig.dpi`, 150 under `style`).
    """
    from pathlib import Path

    import matplotlib
    from matplotlib.image import imsave

    rc = matplotlib.rcParams
    if dpi is None:
        dpi = rc["savefig.dpi"]
    if dpi == "figure":
        dpi = fig.dpi
    engine = fig.get_layout_engine()
    if fig.stale or float(fig.dpi) != float(dpi):
        fig.savefig(path, dpi=dpi)
        return path
    suffix = Path(path).suffix.lower()[1:] or rc["savefig.format"]
    plain = (suffix == "png" and rc["savefig.facecolor"] == "auto" and rc["savefig.edgecolor"] == "auto"
             and not rc["savefig.transparent"] and rc["savefig.bbox"] is None)
    if plain and _RENDERED.get(fig) is _agg_renderer(fig):
        # what FigureCanvasAgg.print_png writes after its draw, from the pixels of the draw already made
        imsave(path, fig.canvas.buffer_rgba(), format="png", origin="upper", dpi=fig.dpi)
        return path
    if engine is None:
        fig.savefig(path, dpi=dpi)
        return path
    with matplotlib.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)   # no engine: savefig draws the figure once, as laid out
    try:
        fig.savefig(path, dpi=dpi)
    finally:
        fig.set_layout_engine(engine)
    return path


#: figure -> the Agg renderer whose pixels hold its last draw (`_renderer`); any later draw drops it
_RENDERED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: the canvases whose draws drop their figure from `_RENDERED`
_WATCHED: weakref.WeakSet = weakref.WeakSet()


def _agg_renderer(fig):
    """The renderer of ``fig``'s canvas where that is matplotlib's own Agg canvas, else None."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return fig.canvas.get_renderer() if type(fig.canvas) is FigureCanvasAgg else None


def _forget_pixels(event):
    _RENDERED.pop(event.canvas.figure, None)


def _renderer(fig):
    """Lay ``fig`` out and draw it; its renderer.

    A figure at the files' resolution (:rc:`savefig.dpi`) on matplotlib's Agg canvas is rendered
    (little dearer than placing the artists without rendering): `save_figure` writes those pixels
    where nothing changes after the draw. Any other figure is laid out and placed, not rendered.
    """
    import matplotlib

    file_dpi = matplotlib.rcParams["savefig.dpi"]
    if _agg_renderer(fig) is None or (file_dpi != "figure" and float(file_dpi) != float(fig.dpi)):
        fig.draw_without_rendering()
        return fig.canvas.get_renderer()
    canvas = fig.canvas
    if canvas not in _WATCHED:   # every draw of the figure drops its pixels
        canvas.mpl_connect("draw_event", _forget_pixels)
        _WATCHED.add(canvas)
    canvas.draw()
    renderer = canvas.get_renderer()
    _RENDERED[fig] = renderer   # after the draw's own draw_event
    return renderer


def _data_artists(ax):
    """The artists of ``ax`` that show data: lines, collections, patches and images (no legend,
    no axes background, no text)."""
    out = [a for a in ax.lines if a.get_visible()]
    out += [c for c in ax.collections if c.get_visible()]
    out += [p for p in ax.patches if p.get_visible()]
    out += [im for im in ax.images if im.get_visible()]
    return out


def _line_hits(line, box) -> bool:
    """Does a drawn line (its segments, or its markers) lie in the display box ``box``?"""
    from matplotlib.path import Path

    xy = np.asarray(line.get_xydata(), dtype=float)
    if xy.size == 0:
        return False
    ok = np.all(np.isfinite(xy), axis=1)
    trans = line.get_transform()
    pts = trans.transform(xy[ok]) if np.any(ok) else np.empty((0, 2))
    if line.get_marker() not in (None, "None", "none", "", " ") and pts.size:
        pad = 0.5 * float(line.get_markersize()) * line.figure.dpi / 72.0
        grown = box.padded(pad)
        if np.any((pts[:, 0] >= grown.x0) & (pts[:, 0] <= grown.x1) & (pts[:, 1] >= grown.y0)
                  & (pts[:, 1] <= grown.y1)):
            return True
    if line.get_linestyle() in ("None", "none", "", " ") or pts.shape[0] == 0:
        return False
    if pts.shape[0] == 1:
        p = pts[0]
        return bool(box.x0 <= p[0] <= box.x1 and box.y0 <= p[1] <= box.y1)
    # each unbroken run of finite vertices is one polyline (NaN breaks the line)
    idx = np.nonzero(ok)[0]
    runs = np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1)
    full = trans.transform(np.where(ok[:, None], xy, 0.0))
    for run in runs:
        if run.size == 1:
            p = full[run[0]]
            if box.x0 <= p[0] <= box.x1 and box.y0 <= p[1] <= box.y1:
                return True
        elif run.size > 1 and Path(full[run]).intersects_bbox(box, filled=False):
            return True
    return False


def _collection_hits(coll, box) -> bool:
    """Scatter offsets in ``box``, or a drawn path (contour, fill, mesh) crossing or covering it."""
    from matplotlib.collections import PathCollection, QuadMesh

    if isinstance(coll, QuadMesh):
        return bool(coll.get_window_extent().overlaps(box))
    if isinstance(coll, PathCollection) and len(coll.get_sizes()):   # scatter: markers at the offsets
        offsets = np.asarray(coll.get_offsets(), dtype=float).reshape(-1, 2)
        offsets = offsets[np.all(np.isfinite(offsets), axis=1)]
        if not offsets.size:
            return False
        pts = coll.get_offset_transform().transform(offsets)
        pad = 0.5 * float(np.sqrt(np.max(coll.get_sizes()))) * coll.figure.dpi / 72.0
        g = box.padded(pad)
        return bool(np.any((pts[:, 0] >= g.x0) & (pts[:, 0] <= g.x1) & (pts[:, 1] >= g.y0) & (pts[:, 1] <= g.y1)))
    fc = np.asarray(coll.get_facecolor()).reshape(-1, 4)
    filled = bool(fc.size and np.any(fc[:, 3] > 0))
    trans = coll.get_transform()
    for p in coll.get_paths():
        tp = trans.transform_path(p)
        if len(tp.vertices) and tp.intersects_bbox(box, filled=filled):
            return True
    return False


def _patch_hits(patch, box) -> bool:
    path = patch.get_transform().transform_path(patch.get_path())
    return bool(len(path.vertices) and path.intersects_bbox(box, filled=patch.get_fill()))


def _hits(artist, box) -> bool:
    from matplotlib.collections import Collection
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if isinstance(artist, Line2D):
        return _line_hits(artist, box)
    if isinstance(artist, Collection):
        return _collection_hits(artist, box)
    if isinstance(artist, AxesImage):
        return bool(artist.get_window_extent().overlaps(box))
    if isinstance(artist, Patch):
        return _patch_hits(artist, box)
    return False


def _legends(fig):
    """(legend, its axes or None for a figure legend) of every legend of the figure."""
    out = [(ax.get_legend(), ax) for ax in fig.axes if ax.get_legend() is not None]
    out += [(lg, None) for lg in fig.legends]
    return out


def _describe(artist) -> str:
    lab = artist.get_label() if hasattr(artist, "get_label") else ""
    lab = "" if lab is None or str(lab).startswith("_") else f" {lab!r}"
    return f"{type(artist).__name__}{lab}"


def legend_overlaps(fig, draw: bool = True) -> list[str]:
    """Every (legend, data artist) pair of ``fig`` whose boxes overlap on the drawn figure.

    A legend's window extent is compared with the display geometry of every data artist of
    every axes of the figure (twins and insets included), clipped to that axes: the vertices and
    segments of lines, the offsets of scatter collections, the paths of contour lines and filled
    areas, meshes, images and patches. Text and the axes' own spines and grid are not data.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    draw : bool
        Lay the figure out and draw it first (the extents are those of the last draw).

    Returns
    -------
    list of str
        One line per overlap, "axes title: legend over artist"; empty when no legend covers data.
    """
    if not _legends(fig):
        return []
    renderer = _renderer(fig) if draw else fig.canvas.get_renderer()
    found = []
    for lg, owner in _legends(fig):
        if not lg.get_visible():
            continue
        box = lg.get_window_extent(renderer)
        for ax in fig.axes:
            inter = box.intersection(box, ax.bbox)
            if inter is None or inter.width <= 0 or inter.height <= 0:
                continue
            for art in _data_artists(ax):
                if _hits(art, inter):
                    where = (owner.get_title() or owner.get_title(loc="left")) if owner is not None else "figure"
                    found.append(f"{where or 'axes'}: legend over {_describe(art)} of axes "
                                 f"{ax.get_title() or ax.get_title(loc='left') or fig.axes.index(ax)}")
    return found


def _box_hits(fig, box) -> bool:
    """Does any data artist of any axes of ``fig`` lie in the display box ``box``?"""
    for ax in fig.axes:
        inter = box.intersection(box, ax.bbox)
        if inter is None or inter.width <= 0 or inter.height <= 0:
            continue
        if any(_hits(a, inter) for a in _data_artists(ax)):
            return True
    return False


def _legend_hits(fig, lg, renderer) -> bool:
    return _box_hits(fig, lg.get_window_extent(renderer))


def _free_inside(fig, ax, lg, renderer):
    """The first place of `_INSIDE` where the legend's box would cover no data, or None."""
    from matplotlib.transforms import Bbox

    w, h = lg.get_window_extent(renderer).size
    pad = lg.borderaxespad * lg.prop.get_size_in_points() * fig.dpi / 72.0
    B = ax.bbox
    xs = {"left": B.x0 + pad, "right": B.x1 - pad - w, "center": B.x0 + 0.5 * (B.width - w)}
    ys = {"upper": B.y1 - pad - h, "lower": B.y0 + pad, "center": B.y0 + 0.5 * (B.height - h)}
    if w + 2 * pad > B.width or h + 2 * pad > B.height:
        return None
    for loc in _INSIDE:
        v, u = loc.split()
        if not _box_hits(fig, Bbox.from_bounds(xs[u], ys[v], w, h)):
            return loc
    return None


def _twins(ax):
    fig = ax.figure
    return [a for a in fig.axes if a is not ax and np.allclose(a.get_position().bounds, ax.get_position().bounds)]


def legend_outside(ax, renderer=None, where: str = "right"):
    """Move the legend of ``ax`` outside it, right of it (``where="right"``: its upper left corner
    beside the axes' upper right one, past the tick labels of the axes and of its twins) or below
    it (``"below"``: centred under the x tick labels and label). The offset is in inches, so it
    holds when the layout resizes the axes."""
    from matplotlib.transforms import ScaledTranslation

    lg = ax.get_legend()
    if lg is None:
        return
    fig = ax.figure
    renderer = renderer or _renderer(fig)
    tight = []
    for a in [ax, *_twins(ax)]:
        shown = [g for g in (a.get_legend(),) if g is not None and g.get_visible()]
        for g in shown:
            g.set_visible(False)
        tight.append(a.get_tightbbox(renderer))
        for g in shown:
            g.set_visible(True)
    if where == "below":
        dy = (ax.bbox.y0 - min(t.y0 for t in tight)) / fig.dpi + 0.06    # [in]
        lg.set_loc("upper center")
        lg.set_bbox_to_anchor((0.5, 0.0), transform=ax.transAxes + ScaledTranslation(0.0, -dy, fig.dpi_scale_trans))
    else:
        dx = (max(t.x1 for t in tight) - ax.bbox.x1) / fig.dpi + 0.06    # [in]
        lg.set_loc("upper left")
        lg.set_bbox_to_anchor((1.0, 1.0), transform=ax.transAxes + ScaledTranslation(dx, 0.0, fig.dpi_scale_trans))
    lg.borderaxespad = 0.0   # the offset above is the gap


def _side(ax, lg, renderer) -> str:
    """Right of the axes, or below them for a legend wider than 40 % of the axes (several columns)."""
    return "below" if lg.get_window_extent(renderer).width > 0.4 * ax.bbox.width else "right"


def place_legends(fig, outside: bool = False):
    """The legend rule, and the title rule: every legend of ``fig`` where no data lies, and every
    text inside the figure; returns ``fig``.

    A legend inside an axes stays where it is when it covers no data; else it moves to the first
    free place of `_INSIDE`; where none is free, or with ``outside``, it moves outside, to the
    right of its axes (and of their twins), or below them when it is wider than 40 % of the axes.
    The figure is laid out and drawn to measure, and the
    check is repeated after each move (constrained layout resizes the axes for the legends
    outside, which changes what an inside legend covers). Figure legends are left where they are
    (they sit outside the axes by construction). Then a title, suptitle or text that reaches
    beyond the figure (a long loop description over axes narrowed by a legend outside) is wrapped
    at word boundaries to the width it has (`fit_texts`), and the legends are checked again.
    """
    items = [(lg, ax) for lg, ax in _legends(fig) if ax is not None]
    out = {}
    if outside and items:
        renderer = _renderer(fig)
        for lg, ax in items:
            out[id(ax)] = _side(ax, lg, renderer)
            legend_outside(ax, renderer, out[id(ax)])
    renderer = _renderer(fig)
    for _ in range(2):
        renderer = _place(fig, items, out, renderer)
        if not fit_texts(fig, renderer):
            break
        renderer = _renderer(fig)
    return fig


def _place(fig, items, out, renderer):
    """The legend loop of `place_legends`; the renderer of the last draw."""
    for _ in range(5):
        relaid = False   # a legend moved outside: the layout changes, so every legend is checked again
        for lg, ax in items:
            if not _legend_hits(fig, lg, renderer):
                continue
            if id(ax) not in out:
                loc = _free_inside(fig, ax, lg, renderer)
                if loc is not None:   # measured at its new place already: no layout change
                    lg.set_loc(loc)
                    lg.set_bbox_to_anchor(None)
                    continue
                out[id(ax)] = _side(ax, lg, renderer)
            legend_outside(ax, renderer, out[id(ax)])
            relaid = True
        if not relaid:
            break
        renderer = _renderer(fig)
    return renderer


def _texts(fig):
    """(text artist, what it is) of every title, suptitle, axis label and text of ``fig``
    (no tick labels: the layout keeps those inside)."""
    from matplotlib.text import Text

    out = [(t, "figure text") for t in fig.texts]
    for ax in fig.axes:
        out += [(t, "axes text" if t in ax.texts else "title") for t in ax.get_children() if isinstance(t, Text)]
        out += [(ax.xaxis.label, "x label"), (ax.yaxis.label, "y label")]
    return [(t, w) for t, w in out if t.get_visible() and t.get_text()]


#: a text may reach this far past the figure's edge [px] (anti-aliasing) before it counts as cut
_EDGE = 1.0


def _beyond(box, fig) -> bool:
    W, H = fig.bbox.width, fig.bbox.height
    return box.x0 < -_EDGE or box.x1 > W + _EDGE or box.y0 < -_EDGE or box.y1 > H + _EDGE


def text_outside(fig, draw: bool = True) -> list[str]:
    """Every title, suptitle, axis label, text and legend of ``fig`` that reaches beyond the
    figure's edges on the drawn figure (it would be cut in the file), and every axis label longer
    than its axes (it runs into the titles or the next panel).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    draw : bool
        Lay the figure out and draw it first (the extents are those of the last draw).

    Returns
    -------
    list of str
        One line per cut artist; empty when everything lies inside the figure.
    """
    renderer = _renderer(fig) if draw else fig.canvas.get_renderer()
    found = [f"{what} {t.get_text()[:60]!r} reaches beyond the figure" for t, what in _texts(fig)
             if _beyond(t.get_window_extent(renderer), fig)]
    for ax in fig.axes:   # an axis label longer than its axes runs into the titles or the next panel
        for lab, size, span in ((ax.xaxis.label, "width", ax.bbox.width), (ax.yaxis.label, "height", ax.bbox.height)):
            if lab.get_visible() and lab.get_text() and getattr(lab.get_window_extent(renderer), size) > span + _EDGE:
                found.append(f"axis label {lab.get_text()[:60]!r} is longer than its axes")
    found += [f"legend of {_describe(owner) if owner is not None else 'the figure'} reaches beyond the figure"
              for lg, owner in _legends(fig) if lg.get_visible() and _beyond(lg.get_window_extent(renderer), fig)]
    return found


def _wrap_keeping_math(text: str, width: int) -> str:
    """``text`` wrapped at spaces to lines of at most ``width`` characters (its own line breaks kept),
    never inside a ``$…$`` mathtext span nor beside an ``=`` (a value stays with its name)."""
    import re
    import textwrap

    lines = []
    for line in text.split("\n"):
        held = re.sub(r"\$[^$]*\$", lambda m: m.group(0).replace(" ", "\x00"), line).replace(" = ", "\x00=\x00")
        wrapped = textwrap.wrap(held, max(width, 8), break_long_words=False, break_on_hyphens=False) or [""]
        lines += [w.replace("\x00", " ") for w in wrapped]
    return "\n".join(lines)


def fit_texts(fig, renderer) -> bool:
    """Wrap every title, suptitle or text of ``fig`` that reaches beyond the figure's left or right
    edge on the last draw (``renderer``) to the width it has there; True when one was wrapped.

    The width a text has is twice the distance from its anchor to the nearer edge for a centred
    text, and the distance to the far edge for a text aligned left or right. Its characters per
    line are those that fit that width at the text's measured mean character width.
    """
    W = fig.bbox.width
    changed = False
    for t, what in _texts(fig):
        if what in ("x label", "y label") or t.get_rotation() != 0:
            continue
        box = t.get_window_extent(renderer)
        if box.x0 >= -_EDGE and box.x1 <= W + _EDGE:
            continue
        ha = t.get_horizontalalignment()
        if ha == "center":
            room = 2.0 * min(box.x0 + 0.5 * box.width, W - box.x0 - 0.5 * box.width)
        elif ha == "right":
            room = box.x1
        else:
            room = W - box.x0
        text = t.get_text()
        longest = max(len(s) for s in text.split("\n"))
        width = int(longest * 0.96 * max(room, 1.0) / box.width)
        if width >= longest:
            continue
        t.set_text(_wrap_keeping_math(text, width))
        changed = True
    return changed
