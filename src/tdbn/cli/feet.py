"""CLI handler for ``python -m tdbn foot-noise CELL``: a yardstick for the foot measures.

    python -m tdbn foot-noise results/walk_root [--std 0 0.05 0.1 0.2 0.5 1] [--parts legs] [--draws 5]

The training motion of a ``root: velocity`` cell with independent Gaussian noise of each
std (degrees) on the angles of the chosen parts, the root left true
(:func:`tdbn.measures.fidelity.foot_slide_under_noise`): the slide speed ratio of the
worse foot and the skating share, each the mean over ``--draws`` seeded draws. The RBM's
round trip (``rbm_roundtrip_foot_slide_speed_ratio``) is such a per-frame error; the table
says how small it must be for a slide target.
"""

from __future__ import annotations

import argparse

import numpy as np

__all__ = ["add_foot_noise", "foot_noise_table", "run_foot_noise"]

PART_GROUPS = {"legs": ("left_leg", "right_leg"), "all": None}


def _at_least(least: float, kind=float):
    def parse(text: str):
        value = kind(text)
        if value < least:
            raise argparse.ArgumentTypeError(f"{text}: must be >= {least}")
        return value
    return parse


def add_foot_noise(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "foot-noise",
        help="how per-frame noise on the leg angles alone moves a training walk's foot slide and skating",
        description="The training motion of a root: velocity cell with Gaussian noise on its angles: "
        "the foot slide speed ratio and the skating share per noise std.",
    )
    p.add_argument("cell", help="a cell folder of a root: velocity experiment (results/walk_root)")
    p.add_argument("--std", type=_at_least(0.0), nargs="+", default=[0.0, 0.05, 0.1, 0.2, 0.5, 1.0],
                   help="noise stds in degrees (default 0 0.05 0.1 0.2 0.5 1)")
    p.add_argument("--parts", choices=sorted(PART_GROUPS), default="legs",
                   help="the angles that get the noise: the two legs' (default) or every joint's")
    p.add_argument("--draws", type=_at_least(1, int), default=5, help="seeded noise draws per std (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    p.set_defaults(func=run_foot_noise)
    return p


def foot_noise_table(cell, stds, parts: str = "legs", draws: int = 5, seed: int = 0):
    """One row per std: ``std_degrees``, ``foot_slide_speed_ratio``, ``foot_skating_share``
    (means over ``draws``), for the training clips of ``cell``."""
    import pandas as pd

    from tdbn.artifacts import ArtifactError, read_artifact
    from tdbn.measures import fidelity
    from tdbn.models.trained import experiment_paths, skeleton_path
    from tdbn.motion.bvh import read_skeleton
    from tdbn.motion.parts import PARTS
    from tdbn.motion.root import split_root_channels

    data = read_artifact(experiment_paths(cell, "visible_crbm")["data"], "data")
    channels = [str(c) for c in data["channels"]]
    joints, root_columns = split_root_channels(channels)
    if not root_columns:
        raise ArtifactError(f"{data.path}: no root channels; foot-noise needs a root: velocity experiment "
                            f"(results/walk_root)")
    group = PART_GROUPS[parts]
    part = np.asarray(data["part"])
    columns = [j for j in joints if group is None or PARTS[int(part[j])] in group]
    skeleton = read_skeleton(skeleton_path(data))
    fps, unit_m = float(data.attrs["fps"]), fidelity.metres_per_unit(skeleton.units["length"])
    angles = np.asarray(data["angles"], dtype=float)
    clean = fidelity.foot_slide_speeds(fidelity.foot_tracks(skeleton, channels, angles), fps, unit_m)
    rng = np.random.default_rng(seed)
    rows = []
    for std in stds:
        draws_out = [fidelity.foot_slide_under_noise(skeleton, channels, angles, columns, std, fps, unit_m, rng,
                                                     clean_speeds=clean)
                     for _ in range(draws if std > 0 else 1)]
        ratio, share = np.mean(draws_out, axis=0)
        rows.append({"std_degrees": float(std), "foot_slide_speed_ratio": float(ratio),
                     "foot_skating_share": float(share)})
    return pd.DataFrame(rows)


def run_foot_noise(args: argparse.Namespace) -> int:
    table = foot_noise_table(args.cell, args.std, args.parts, args.draws, args.seed)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    return 0
