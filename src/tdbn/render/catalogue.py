"""Which thesis figure needs which scenarios: the one list the DAG and the figure code read.

Kept apart from :mod:`tdbn.render.figures` so that building the DAG (which only needs the
file names an experiment gets) imports neither matplotlib nor pandas.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["BENDS", "FIGURE_SCENARIOS", "figure_names"]

#: The bend scenarios of figures 5.9 and 5.10, top to bottom.
BENDS = ("bend_complete", "bend_interrupted_mid", "bend_interrupted_early")

#: figure file name (no suffix) -> the scenarios it draws (all must exist), in thesis order.
FIGURE_SCENARIOS: dict[str, tuple[str, ...]] = {
    "fig5_1": ("walk_long",),
    "fig5_2": ("perturbed",),
    "fig5_3": ("left_leg_shift",),
    "fig5_4": ("left_leg_shift",),
    "fig5_5": ("walk_to_run",),
    "fig5_6": ("ramp_up", "ramp_down"),
    "fig5_7": ("walk_to_run", "ramp_up", "transitions_stochastic"),
    "fig5_8": ("bifurcation_sweep",),
    "fig5_9": BENDS,
    "fig5_10": BENDS,
}


def figure_names(scenarios: Iterable[str]) -> list[str]:
    """The figure files (``fig5_<N>``, no suffix) an experiment with these scenarios gets,
    e.g. for the outputs of a Snakemake rule."""
    have = set(scenarios)
    return [name for name, needs in FIGURE_SCENARIOS.items() if set(needs) <= have]
