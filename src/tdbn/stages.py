"""The pipeline stages: read the previous artefacts, call the library, write one artefact.

Each function takes the experiment's config section (see :mod:`tdbn.config`) and
paths, and is what one Snakemake rule runs (through ``python -m tdbn <stage>``).
Progress goes to stderr, which the rule sends to its log file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tdbn import artifacts
from tdbn.dataset import build_dataset


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def preprocess(section: dict[str, Any], root: str | Path, output: str | Path) -> Path:
    """CMU clips -> ``data.h5``."""
    data = build_dataset(root, section["clips"], section["control"], section["crbm"]["hidden"], section["fps"])
    log(f"{section['experiment']}: {len(data.angles)} frames at {data.fps:g} fps from "
        f"{len(data.clip_names)} clips ({', '.join(data.clip_names)}), {len(data.channels)} channels")
    return artifacts.write_artifact(
        output, "data", data.datasets(), section=section, inputs=data.inputs,
        attrs={"fps": data.fps, "source_fps": data.source_fps},
    )


def run(args: argparse.Namespace) -> int:
    """Dispatch ``python -m tdbn <stage>``."""
    if args.stage == "preprocess":
        preprocess(args.section, args.root, args.output)
    else:  # pragma: no cover - argparse only offers known stages
        raise ValueError(f"unknown stage {args.stage}")
    return 0
