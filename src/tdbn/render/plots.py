"""The figures of chapter 5 as pure functions: arrays in, a matplotlib Figure out.

Nothing here reads artefacts, fits a PCA or runs kinematics (that is
:mod:`tdbn.render.figures`); nothing touches pyplot's global state. Every figure is a
:class:`matplotlib.figure.Figure` with an Agg canvas, built inside
:func:`style_context` so that the one fixed :class:`Style` (fonts, sizes, dpi, line
widths, colours, hinting) decides every pixel, whatever the user's matplotlibrc says;
:func:`save_figure` renders under the same style and writes atomically. Two renders
of the same arrays give the same PNG bytes, in one process or in two.

Figure functions (thesis chapter 5):

=============================  ==============================================
:func:`film_strip_figure`      5.1, 5.3, 5.5 (with ``level``), 5.9 (rows)
:func:`limit_cycle_figure`     5.2 (a) perturbed paths, (b) start and end
:func:`femur_figure`           5.4 femur angles around the left-leg shift
:func:`hysteresis_figure`      5.6 (a, b) PC 1 and g over time, (c) PC 1 vs g
:func:`state_space_figure`     5.7 and 5.10: paths over the training motions
:func:`bifurcation_figure`     5.8 attractor extent along PC 1 against g
=============================  ==============================================

The perturbation knobs the golden-image tests use are part of the style:
``Style(linewidth_scale=1.5)`` draws every line thicker, ``STYLE.recolor(run=...)``
changes one named colour.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import matplotlib
import matplotlib.style
import numpy as np

from tdbn.files import atomic_write_bytes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

__all__ = [
    "Style",
    "STYLE",
    "StripRow",
    "PathPanel",
    "Ramp",
    "style_context",
    "new_figure",
    "render_png",
    "save_figure",
    "film_strip_figure",
    "limit_cycle_figure",
    "femur_figure",
    "hysteresis_figure",
    "state_space_figure",
    "bifurcation_figure",
]

# Named colours; the thesis captions fix some: fig 5.4 left leg red, right leg blue;
# fig 5.10 walking green, bending blue, running pink; fig 5.2-b start points blue.
COLORS: Mapping[str, str] = MappingProxyType({
    "walk": "#2ca02c",
    "run": "#e377c2",
    "bend": "#1f77b4",
    "generated": "#111111",
    "path": "#8c8c8c",
    "cycle": "#000000",
    "start": "#1f3fbf",
    "end": "#d62728",
    "left": "#d62728",
    "right": "#1f77b4",
    "trunk": "#333333",
    "level": "#444444",
    "ground": "#bbbbbb",
    "mark": "#555555",
    "up": "#d95f02",
    "down": "#7570b3",
    "bistable": "#d9d9d9",
    "path0": "#111111",
    "path1": "#d95f02",
    "path2": "#7570b3",
    "path3": "#8c564b",
})


@dataclass(frozen=True)
class Style:
    """The one fixed look of every figure.

    ``linewidth_scale`` multiplies every line width (data lines, axes, ticks, patches,
    markers' edges); ``colors`` maps the names used by the figure functions to
    colours. Sizes are in points, the page width in inches; ``dpi`` fixes the pixels.
    """

    font_family: str = "DejaVu Sans"
    font_size: float = 9.0
    title_size: float = 10.0
    suptitle_size: float = 11.0
    dpi: int = 100
    width_in: float = 10.0
    linewidth_scale: float = 1.0
    colors: Mapping[str, str] = field(default_factory=lambda: COLORS)

    def color(self, name: str) -> str:
        return self.colors[name]

    def lw(self, width: float) -> float:
        """A line width in points, scaled by ``linewidth_scale``."""
        return float(width) * self.linewidth_scale

    def recolor(self, **colors: str) -> "Style":
        """This style with some named colours replaced."""
        unknown = set(colors) - set(self.colors)
        if unknown:
            raise KeyError(f"unknown colour names {sorted(unknown)}")
        return replace(self, colors=MappingProxyType({**self.colors, **colors}))

    def rc(self) -> dict:
        """rcParams on top of matplotlib's defaults (see :func:`style_context`)."""
        s = self.linewidth_scale
        return {
            "font.family": self.font_family,
            "font.sans-serif": [self.font_family],
            "mathtext.fontset": "dejavusans",
            "font.size": self.font_size,
            "axes.titlesize": self.title_size,
            "axes.labelsize": self.font_size,
            "xtick.labelsize": self.font_size - 1,
            "ytick.labelsize": self.font_size - 1,
            "legend.fontsize": self.font_size - 1,
            "figure.titlesize": self.suptitle_size,
            "figure.dpi": self.dpi,
            "savefig.dpi": self.dpi,
            "savefig.facecolor": "white",
            "figure.facecolor": "white",
            "axes.facecolor": "white",
            "lines.linewidth": 1.5 * s,
            "lines.markeredgewidth": 1.0 * s,
            "axes.linewidth": 0.8 * s,
            "patch.linewidth": 1.0 * s,
            "hatch.linewidth": 1.0 * s,
            "grid.linewidth": 0.8 * s,
            "xtick.major.width": 0.8 * s,
            "ytick.major.width": 0.8 * s,
            "xtick.minor.width": 0.6 * s,
            "ytick.minor.width": 0.6 * s,
            "legend.frameon": False,
            "axes.spines.top": False,
            "axes.spines.right": False,
            # determinism, as matplotlib.testing.setup() does it
            "text.hinting": "none",
            "svg.hashsalt": "tdbn",
            "path.simplify": False,
            "image.resample": False,
            "figure.constrained_layout.use": False,
        }


STYLE = Style()


@contextlib.contextmanager
def style_context(style: Style = STYLE) -> Iterator[None]:
    """matplotlib's defaults (not the user's matplotlibrc) plus the fixed style, for
    the duration of building or rendering one figure; restored afterwards."""
    with matplotlib.style.context(["default", style.rc()], after_reset=True):
        yield


def new_figure(width_in: float, height_in: float, style: Style = STYLE, layout: str | None = None) -> Figure:
    """An empty Figure with an Agg canvas (no pyplot). Call inside :func:`style_context`."""
    fig = Figure(figsize=(width_in, height_in), dpi=style.dpi, layout=layout)
    FigureCanvasAgg(fig)
    fig._tdbn_style = style  # save_figure renders under the style the figure was built with
    return fig


def render_png(fig: Figure, style: Style | None = None) -> bytes:
    """The PNG bytes of a figure, rendered under its style; no timestamp or version
    metadata, so the bytes depend on the pixels alone."""
    style = style or getattr(fig, "_tdbn_style", STYLE)
    buffer = io.BytesIO()
    with style_context(style):
        fig.savefig(buffer, format="png", dpi=style.dpi, metadata={"Software": None})
    return buffer.getvalue()


def save_figure(fig: Figure, path: str | Path, style: Style | None = None) -> Path:
    """Write a figure as PNG atomically: a temporary file beside ``path``, then
    ``os.replace``; a failed render leaves nothing at ``path``."""
    return atomic_write_bytes(path, render_png(fig, style))


# ----------------------------------------------------------------------------
# Film strips (figures 5.1, 5.3, 5.5, 5.9)
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class StripRow:
    """One film strip: stick figures of consecutive frames, left to right.

    xy : (F, J, 2) side-view joint positions (horizontal: the body's forward
        direction, vertical: up) in skeleton units, feet on y = 0, each frame centred
        on its own root; the strip adds ``k * spacing`` to the k-th frame.
    frames : (F,) frame numbers (tick labels).
    band : optional (F,) colour names (e.g. the motion the control asks for), drawn
        as a bar under the feet.
    level : optional (F,) a control value (the gait parameter g), drawn in a small
        panel under the strip.
    marks : frame number -> text, a dashed vertical line at that frame.
    """

    label: str
    xy: np.ndarray
    frames: np.ndarray
    band: Sequence[str] | None = None
    level: np.ndarray | None = None
    marks: Mapping[int, str] = field(default_factory=dict)


def film_strip_figure(
    rows: Sequence[StripRow],
    segments: Sequence[tuple[int, int, str]],
    *,
    title: str,
    spacing: float,
    tick_every: int = 10,
    band_legend: Mapping[str, str] | None = None,
    level_label: str = "g",
    frame_label: str = "frame",
    style: Style = STYLE,
) -> Figure:
    """Stick figures of generated motion, each frame ``spacing`` to the right of the
    previous one (thesis figure 5.1's layout); several rows share one horizontal scale
    so that equal frames line up.

    segments : (parent joint, child joint, colour name) of each bone.
    band_legend : colour name -> legend text of the band colours.
    """
    with style_context(style):
        return _film_strip(rows, segments, title, spacing, tick_every, band_legend, level_label, frame_label, style)


def _film_strip(rows, segments, title, spacing, tick_every, band_legend, level_label, frame_label, style):
    pieces = [np.asarray(r.xy, dtype=float) for r in rows]
    x_of = [np.arange(len(r.frames)) * spacing for r in rows]
    height = max(float(np.nanmax(p[..., 1])) for p in pieces)
    band_h = 0.06 * height
    xmin = min(float(np.nanmin(p[..., 0] + x[:, None])) for p, x in zip(pieces, x_of)) - 0.04 * height
    xmax = max(float(np.nanmax(p[..., 0] + x[:, None])) for p, x in zip(pieces, x_of)) + 0.04 * height
    has_band = any(r.band is not None for r in rows)
    ymin = -(2.2 * band_h if has_band else 0.3 * band_h)
    ymax = 1.06 * height + (0.25 * height if any(r.marks for r in rows) else 0.0)

    # Layout in inches: equal aspect, so the strip height follows from its width.
    width = style.width_in
    left, right = 0.3, 0.2
    axes_w = width - left - right
    strip_h = axes_w * (ymax - ymin) / (xmax - xmin)
    row_title, ticks, level_h, level_gap = 0.28, 0.26, 0.75, 0.4  # level_gap: its ticks and label
    top = 0.25 + 0.2 * (title.count("\n") + 1)
    bottom = 0.34 if (band_legend or segments) else 0.12
    blocks = [row_title + strip_h + ticks + ((level_h + level_gap) if r.level is not None else 0.0) for r in rows]
    total = top + sum(blocks) + bottom
    fig = new_figure(width, total, style)
    fig.suptitle(title, y=1 - 0.12 / total, va="top")

    y = total - top
    present = {g for _, _, g in segments}
    groups = [g for g in _GROUP_ORDER if g in present] + sorted(present - set(_GROUP_ORDER))
    for row, xy, offsets in zip(rows, pieces, x_of):
        y -= row_title + strip_h
        ax = fig.add_axes([left / width, y / total, axes_w / width, strip_h / total])
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(row.label, loc="left", pad=3)
        for spine in ("left", "top", "right", "bottom"):
            ax.spines[spine].set_visible(False)
        ax.set_yticks([])
        ax.axhline(0.0, color=style.color("ground"), lw=style.lw(0.8), zorder=0)
        moved = xy.copy()
        moved[..., 0] += offsets[:, None]
        for group in groups:
            pairs = [(a, b) for a, b, g in segments if g == group]
            lines = moved[:, [a for a, _ in pairs]], moved[:, [b for _, b in pairs]]
            segs = np.stack(lines, axis=2).reshape(-1, 2, 2)
            ax.add_collection(LineCollection(segs, colors=style.color(group), linewidths=style.lw(1.0),
                                             capstyle="round", joinstyle="round", zorder=2))
        if row.band is not None:
            for x0, name in zip(offsets, row.band):
                ax.add_patch(Rectangle((x0 - spacing / 2, -1.8 * band_h), spacing, band_h, lw=0,
                                       facecolor=style.color(name), zorder=1))
        frames = np.asarray(row.frames)
        for frame, text in row.marks.items():
            hits = np.flatnonzero(frames == frame)
            if hits.size == 0:
                continue
            k = int(hits[0])
            ax.axvline(offsets[k], ymin=0.0, ymax=1.0, color=style.color("mark"), lw=style.lw(0.8),
                       ls=(0, (4, 3)), zorder=1)
            ax.text(offsets[k] + 0.05 * height, 1.12 * height, text, ha="left", va="bottom",
                    fontsize=style.font_size - 1, color=style.color("mark"))
        tick_k = np.flatnonzero(frames % tick_every == 0)
        ax.set_xticks(offsets[tick_k], [str(int(f)) for f in frames[tick_k]])
        ax.tick_params(axis="x", length=2, pad=1)
        y -= ticks
        if row.level is not None:
            y -= level_h
            lax = fig.add_axes([left / width, y / total, axes_w / width, level_h / total])
            lax.set_xlim(xmin, xmax)
            lax.step(offsets, np.asarray(row.level, dtype=float), where="mid", color=style.color("level"),
                     lw=style.lw(1.5))
            lax.set_ylim(-0.15, 1.15)
            lax.set_yticks([0, 1])
            lax.set_ylabel(level_label, rotation=0, ha="right", va="center", labelpad=2)
            lax.set_xticks(offsets[tick_k], [str(int(f)) for f in frames[tick_k]])
            lax.tick_params(axis="x", length=2, pad=1)
            lax.set_xlabel(frame_label, labelpad=1)
            y -= level_gap
    handles = [Line2D([], [], color=style.color(g), lw=style.lw(1.5), label=_GROUP_TEXT.get(g, g)) for g in groups]
    for name, text in (band_legend or {}).items():
        handles.append(Patch(facecolor=style.color(name), lw=0, label=text))
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=len(handles), bbox_to_anchor=(0.5, 0.0),
                   borderaxespad=0.3, handlelength=1.6)
    return fig


_GROUP_ORDER = ("left", "trunk", "right")  # the far (left) limbs first, the near ones on top
_GROUP_TEXT = {"left": "left limbs", "right": "right limbs", "trunk": "trunk and head"}


# ----------------------------------------------------------------------------
# 2-D state space (figures 5.2, 5.7, 5.10)
# ----------------------------------------------------------------------------
def _limits(arrays: Sequence[np.ndarray], pad: float = 0.06) -> tuple[tuple[float, float], tuple[float, float]]:
    points = np.concatenate([np.asarray(a, dtype=float).reshape(-1, 2) for a in arrays])
    points = points[np.all(np.isfinite(points), axis=1)]
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    lo, hi = lo - pad * span, hi + pad * span
    return (float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))


def _pc_axes(ax, xlim, ylim) -> None:
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")


def limit_cycle_figure(
    paths: np.ndarray,
    cycle: np.ndarray,
    *,
    title: str,
    panel_titles: tuple[str, str] = ("(a) motion paths", "(b) where they start and end"),
    style: Style = STYLE,
) -> Figure:
    """Thesis figure 5.2: (a) the perturbed runs as dotted paths converging on the
    unperturbed cycle (dark); (b) their start and end points.

    paths : (R, T, 2) runs in the PCA plane; cycle : (C, 2) the unperturbed cycle.
    """
    with style_context(style):
        paths = np.asarray(paths, dtype=float)
        cycle = np.asarray(cycle, dtype=float)
        fig = new_figure(style.width_in, 4.6, style, layout="constrained")
        fig.suptitle(title)
        ax_a, ax_b = fig.subplots(1, 2, sharex=True, sharey=True)
        xlim, ylim = _limits([paths, cycle])
        for r in range(paths.shape[0]):
            ax_a.plot(paths[r, :, 0], paths[r, :, 1], ls=":", lw=style.lw(1.0), color=style.color("path"))
        for ax in (ax_a, ax_b):
            ax.plot(cycle[:, 0], cycle[:, 1], color=style.color("cycle"), lw=style.lw(2.0),
                    alpha=1.0 if ax is ax_a else 0.35)
            _pc_axes(ax, xlim, ylim)
        ax_b.plot(paths[:, 0, 0], paths[:, 0, 1], ls="none", marker="o", ms=4, color=style.color("start"),
                  mec="none")
        ax_b.plot(paths[:, -1, 0], paths[:, -1, 1], ls="none", marker="x", ms=5, color=style.color("end"),
                  mew=style.lw(1.2))
        ax_a.set_title(panel_titles[0])
        ax_b.set_title(panel_titles[1])
        ax_b.tick_params(labelleft=True)
        handles = [
            Line2D([], [], ls=":", lw=style.lw(1.0), color=style.color("path"), label=f"motion path ({paths.shape[0]} runs)"),
            Line2D([], [], lw=style.lw(2.0), color=style.color("cycle"), label="unperturbed walk (limit cycle)"),
            Line2D([], [], ls="none", marker="o", ms=4, mec="none", color=style.color("start"), label="motion start"),
            Line2D([], [], ls="none", marker="x", ms=5, mew=style.lw(1.2), color=style.color("end"), label="motion end"),
        ]
        fig.legend(handles=handles, loc="outside lower center", ncol=4)
        return fig


@dataclass(frozen=True)
class PathPanel:
    """One panel of generated paths in the PCA plane.

    paths : (R, T, 2); colors : one colour name per run; marks : (R,) frame of each
    run to mark with a dot (e.g. the control switch), or None.
    """

    title: str
    paths: np.ndarray
    colors: Sequence[str]
    marks: Sequence[int] | None = None
    mark_label: str = "control switch"
    linewidth: float = 0.9


def state_space_figure(
    panels: Sequence[PathPanel],
    references: Mapping[str, Sequence[np.ndarray]],
    *,
    title: str,
    reference_labels: Mapping[str, str],
    path_label: str = "generated motion",
    style: Style = STYLE,
) -> Figure:
    """Thesis figures 5.7 and 5.10: generated paths over the training motions in
    the PCA plane, one panel per scenario, all panels on the same axes limits.

    references : colour name -> list of (N, 2) training segments (one per clip),
    drawn as wide pale lines; reference_labels : colour name -> legend text.
    """
    with style_context(style):
        n = len(panels)
        fig = new_figure(style.width_in, 4.3 if n > 1 else 5.0, style, layout="constrained")
        fig.suptitle(title)
        axes = np.atleast_1d(fig.subplots(1, n, sharex=True, sharey=True))
        xlim, ylim = _limits([p.paths for p in panels] + [s for segs in references.values() for s in segs])
        for ax, panel in zip(axes, panels):
            for name, segments in references.items():
                for seg in segments:
                    seg = np.asarray(seg, dtype=float)
                    ax.plot(seg[:, 0], seg[:, 1], color=style.color(name), lw=style.lw(5.0), alpha=0.45,
                            solid_capstyle="round", zorder=1)
            paths = np.asarray(panel.paths, dtype=float)
            for r in range(paths.shape[0]):
                color = style.color(panel.colors[r])
                ax.plot(paths[r, :, 0], paths[r, :, 1], color=color, lw=style.lw(panel.linewidth), zorder=3)
                ax.plot(paths[r, 0, 0], paths[r, 0, 1], ls="none", marker="o", ms=5, mfc="white", mec=color,
                        mew=style.lw(1.2), zorder=4)
                if panel.marks is not None and panel.marks[r] >= 0:
                    k = int(panel.marks[r])
                    ax.plot(paths[r, k, 0], paths[r, k, 1], ls="none", marker="D", ms=5, color=color,
                            mec="white", mew=style.lw(0.6), zorder=5)
            ax.set_title(panel.title)
            _pc_axes(ax, xlim, ylim)
            ax.tick_params(labelleft=True)
        handles = [Line2D([], [], color=style.color(name), lw=style.lw(5.0), alpha=0.45, label=reference_labels[name])
                   for name in references]
        handles.append(Line2D([], [], color=style.color("generated"), lw=style.lw(0.9), label=path_label))
        handles.append(Line2D([], [], ls="none", marker="o", ms=5, mfc="white", mec=style.color("generated"),
                              mew=style.lw(1.2), label="start"))
        if any(p.marks is not None for p in panels):
            label = next(p.mark_label for p in panels if p.marks is not None)
            handles.append(Line2D([], [], ls="none", marker="D", ms=5, color=style.color("generated"),
                                  mec="white", label=label))
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles))
        return fig


# ----------------------------------------------------------------------------
# Time series (figures 5.4, 5.6) and the bifurcation diagram (5.8)
# ----------------------------------------------------------------------------
def femur_figure(
    frames: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
    shift_frame: int,
    *,
    title: str,
    ylabel: str = "femur flexion rx (degrees)",
    xlabel: str = "frame",
    labels: tuple[str, str] = ("left femur (lfemur.rx)", "right femur (rfemur.rx)"),
    style: Style = STYLE,
) -> Figure:
    """Thesis figure 5.4: left (red) and right (blue) femur angle over time, the
    left-leg shift marked."""
    with style_context(style):
        fig = new_figure(style.width_in, 3.6, style, layout="constrained")
        fig.suptitle(title)
        ax = fig.subplots()
        ax.plot(frames, left, color=style.color("left"), lw=style.lw(1.4), label=labels[0])
        ax.plot(frames, right, color=style.color("right"), lw=style.lw(1.4), label=labels[1])
        ax.axvline(shift_frame, color=style.color("mark"), lw=style.lw(1.0), ls=(0, (4, 3)),
                   label=f"left leg shifted half a cycle (frame {shift_frame})")
        ax.set_xlim(float(frames[0]), float(frames[-1]))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        fig.legend(loc="outside lower center", ncol=3)
        return fig


@dataclass(frozen=True)
class Ramp:
    """One ramp of the gait parameter: ``pc1`` and ``level`` (T,) against ``time_s``;
    ``switch_frame`` where the gait changes (-1: never), at ``switch_level`` of g."""

    label: str
    time_s: np.ndarray
    pc1: np.ndarray
    level: np.ndarray
    switch_frame: int
    switch_level: float
    color: str


def hysteresis_figure(up: Ramp, down: Ramp, *, title: str, style: Style = STYLE) -> Figure:
    """Thesis figure 5.6: (a), (b) PC 1 of each ramp with g over time; (c) PC 1
    against g for both, the hysteresis loop, each switch level marked."""
    with style_context(style):
        fig = new_figure(style.width_in, 4.2, style, layout="constrained")
        fig.get_layout_engine().set(wspace=0.08)
        fig.suptitle(title)
        axes = fig.subplots(1, 3, width_ratios=[1, 1, 1.1])
        pcs = np.concatenate([up.pc1, down.pc1])
        span = float(np.nanmax(pcs) - np.nanmin(pcs)) or 1.0
        ylim = (float(np.nanmin(pcs)) - 0.06 * span, float(np.nanmax(pcs)) + 0.06 * span)
        for ax, ramp, letter in zip(axes[:2], (up, down), "ab"):
            ax.plot(ramp.time_s, ramp.pc1, color=style.color(ramp.color), lw=style.lw(1.2))
            ax.set_ylim(*ylim)
            ax.set_xlim(float(ramp.time_s[0]), float(ramp.time_s[-1]))
            ax.set_xlabel("time (s)")
            ax.set_ylabel("PC 1")
            ax.set_title(f"({letter}) {ramp.label}")
            gax = ax.twinx()
            gax.plot(ramp.time_s, ramp.level, color=style.color("level"), lw=style.lw(1.5), ls=(0, (5, 2)))
            gax.set_ylim(-0.05, 1.05)
            gax.set_ylabel("gait parameter g")
            gax.spines["right"].set_visible(True)
            if ramp.switch_frame >= 0:
                ax.axvline(float(ramp.time_s[ramp.switch_frame]), color=style.color(ramp.color), lw=style.lw(1.2),
                           ls=(0, (4, 2)))
        ax = axes[2]
        for ramp in (up, down):
            ax.plot(ramp.level, ramp.pc1, color=style.color(ramp.color), lw=style.lw(1.0))
            if np.isfinite(ramp.switch_level):
                ax.axvline(ramp.switch_level, color=style.color(ramp.color), lw=style.lw(1.2), ls=(0, (4, 2)))
        ax.set_xlim(-0.03, 1.03)
        ax.set_ylim(*ylim)
        ax.set_xlabel("gait parameter g")
        ax.set_ylabel("PC 1")
        ax.set_title("(c) hysteresis")
        handles = [
            Line2D([], [], color=style.color("level"), lw=style.lw(1.5), ls=(0, (5, 2)), label="gait parameter g"),
            Line2D([], [], color=style.color(up.color), lw=style.lw(1.2), label=f"PC 1, {up.label}"),
            Line2D([], [], color=style.color(down.color), lw=style.lw(1.2), label=f"PC 1, {down.label}"),
        ]
        for ramp in (up, down):
            text = f"g = {ramp.switch_level:.2f}" if np.isfinite(ramp.switch_level) else "none"
            handles.append(Line2D([], [], color=style.color(ramp.color), lw=style.lw(1.2), ls=(0, (4, 2)),
                                  label=f"switch, {ramp.label}: {text}"))
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), columnspacing=1.2)
        return fig


def bifurcation_figure(
    levels: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    starts: Sequence[str],
    bistable: tuple[float, float],
    *,
    title: str,
    start_labels: Mapping[str, str],
    kept: np.ndarray | None = None,
    step: float | None = None,
    style: Style = STYLE,
) -> Figure:
    """Thesis figure 5.8: per level of g and start (column s of ``low``/``high``,
    started on attractor ``starts[s]``), the settled attractor's extent along PC 1 as a
    vertical bar, one shaded branch per start; the bistable range shaded.

    levels : (L,); low, high : (L, S); kept : (L, S) bool, whether the run ended on
    the gait it started on (filled marker) or switched (open marker); bistable :
    (lowest, highest) bistable level, NaN if none; step : grid spacing (default from ``levels``), the bistable band
    extends half a step beyond its outer levels.
    """
    with style_context(style):
        levels = np.asarray(levels, dtype=float)
        low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        order = np.argsort(levels, kind="stable")
        levels, low, high = levels[order], low[order], high[order]
        kept = np.ones(low.shape, dtype=bool) if kept is None else np.asarray(kept, dtype=bool)[order]
        if step is None:
            diffs = np.diff(np.unique(levels))
            step = float(diffs.min()) if diffs.size else 0.1
        fig = new_figure(8.0, 4.8, style, layout="constrained")
        fig.suptitle(title)
        ax = fig.subplots()
        lo, hi = bistable
        handles = []
        if np.isfinite(lo) and np.isfinite(hi):
            ax.axvspan(lo - step / 2, hi + step / 2, color=style.color("bistable"), lw=0, zorder=0)
            handles.append(Patch(facecolor=style.color("bistable"), lw=0,
                                 label=f"bistable: g = {lo:.2f} to {hi:.2f}"))
        else:
            handles.append(Patch(facecolor="none", lw=0, label="no bistable level in the sweep"))
        offsets = (np.arange(len(starts)) - (len(starts) - 1) / 2) * 0.18 * step
        for s, start in enumerate(starts):
            color = style.color(start)
            x = levels + offsets[s]
            ax.fill_between(x, low[:, s], high[:, s], color=color, alpha=0.15, lw=0, zorder=1)
            ax.vlines(x, low[:, s], high[:, s], color=color, lw=style.lw(2.0), zorder=2)
            middle = (low[:, s] + high[:, s]) / 2
            ax.plot(x[kept[:, s]], middle[kept[:, s]], ls="none", marker="o", ms=4.5, color=color,
                    mec=color, mew=style.lw(1.0), zorder=3)
            ax.plot(x[~kept[:, s]], middle[~kept[:, s]], ls="none", marker="o", ms=4.5, mfc="white",
                    mec=color, mew=style.lw(1.0), zorder=3)
            handles.append(Line2D([], [], color=color, lw=style.lw(2.0), label=start_labels[start]))
        handles.append(Line2D([], [], ls="none", marker="o", ms=4.5, color=style.color("mark"),
                              label="kept its gait"))
        handles.append(Line2D([], [], ls="none", marker="o", ms=4.5, mfc="white", mec=style.color("mark"),
                              mew=style.lw(1.0), label="switched gait"))
        ax.set_xlim(levels[0] - step, levels[-1] + step)
        ax.set_xlabel("gait parameter g (held)")
        ax.set_ylabel("PC 1 extent of the settled motion")
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), columnspacing=1.2)
        return fig
