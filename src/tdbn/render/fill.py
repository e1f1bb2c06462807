"""The fill-in figure in the style of Taylor, Hinton and Roweis (2006): true against filled angles."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from tdbn.render.plots import STYLE, Style, new_figure, style_context

__all__ = ["fill_figure"]

# One colour per method; the truth is drawn black, under them.
METHOD_COLORS = {"tdbn": "#d62728", "nearest": "#1f77b4", "scaled_nearest": "#2ca02c", "visible_crbm": "#9467bd"}


def fill_figure(truth: np.ndarray, filled: Mapping[str, np.ndarray], channels: Sequence[str], from_frame: int,
                *, fps: float, title: str, style: Style = STYLE) -> Figure:
    """One panel per channel: the true angle (T,) and each method's filled angle over time.

    ``truth`` (T, C) and ``filled[method]`` (T, C) in degrees, columns as ``channels``;
    the frame the channels go missing from is marked.
    """
    seconds = np.arange(len(truth)) / fps
    with style_context(style):
        fig = new_figure(style.width_in, 2.4 * len(channels) + 0.8, style, layout="constrained")
        fig.suptitle(title)
        axes = np.atleast_1d(fig.subplots(len(channels), 1, sharex=True))
        for k, (ax, channel) in enumerate(zip(axes, channels)):
            ax.plot(seconds, truth[:, k], color="#000000", lw=style.lw(2.0), label="true")
            for method, angles in filled.items():
                ax.plot(seconds[from_frame:], angles[from_frame:, k], color=METHOD_COLORS.get(method, "#7f7f7f"),
                        lw=style.lw(1.3), ls=(0, (5, 2)), label=f"filled: {method}")
            ax.axvline(from_frame / fps, color=style.color("mark"), lw=style.lw(1.0), ls=(0, (2, 2)),
                       label=f"missing from frame {from_frame}")
            ax.set_ylabel(f"{channel} (degrees)")
        axes[-1].set_xlabel("time (s)")
        axes[-1].set_xlim(float(seconds[0]), float(seconds[-1]))
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
        return fig
