"""``python -m tdbn <command>``: the one command-line entry.

Inspection and conversion commands (``validate``, ``positions``, ``inspect``,
``export``, ``play``, ``bench``, ``fill``, ``fill-table``, ``study-tables``, ``study-figure``,
``docs``, ``foot-noise``, ``stale``) and one command per pipeline stage, which the
Snakemake rules call with the experiment's config section as JSON
(``--section``). Errors the user can act on (bad input files, bad config, a
diverging training run) are printed as one ``error:`` line, exit status 1.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from tdbn._version import __version__
from tdbn.experiments.config import section_argument


def _run_inspect(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tdbn.artifacts import ArtifactError, describe, describe_cell

    for path in args.files:
        if Path(path).is_dir():
            print(describe_cell(path))
        elif Path(path).is_file():
            print(describe(path))
        else:
            raise ArtifactError(f"{path}: no such file or cell folder")
    return 0


def _run_write_cell(args: argparse.Namespace) -> int:
    from tdbn.artifacts import write_cell

    print(write_cell(args.output, args.record))
    return 0


def _run_fetch(args: argparse.Namespace) -> int:
    from tdbn.motion import cmu

    if not args.sha256:
        raise cmu.DataSourceError(f"{args.output}: no SHA-256 is pinned for this file in the config")
    path = cmu.fetch(args.output, args.url, args.sha256)
    print(f"{path}: present, sha256 {args.sha256}")
    return 0


def _run_stage(args: argparse.Namespace) -> int:
    from tdbn.experiments import stages

    return stages.run(args)


def _add_stage(sub, name: str, help_text: str, *options: tuple[str, dict]) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help_text)
    parser.add_argument("--section", type=section_argument, required=True, help="the experiment's config section (JSON)")
    parser.add_argument("--output", required=True, help="artefact to write")
    for flag, kwargs in options:
        parser.add_argument(flag, **kwargs)
    parser.set_defaults(func=_run_stage, stage=name)
    return parser


# command -> (module of tdbn.cli, function adding its subparser): imported only when needed,
# so that a stage job (135 per DAG) does not import what the other commands use
_COMMAND_MODULES = {
    "validate": ("acclaim", "add_validate"), "positions": ("acclaim", "add_positions"),
    "bend-window": ("acclaim", "add_bend_window"),
    "export": ("export", "add_export"), "animate": ("export", "add_animate"),
    "figures": ("figures", "add_figures"), "amplitude-figure": ("figures", "add_amplitude_figure"),
    "play": ("player", "add_play"),
    "fill": ("fill", "add_fill"), "fill-table": ("fill", "add_fill_table"),
    "docs": ("docs", "add_docs"), "foot-noise": ("feet", "add_foot_noise"),
    "stale": ("stale", "add_stale"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; with ``command`` (the first word of argv), only what that
    command needs: the module of a command in :data:`_COMMAND_MODULES`, none for a stage."""
    import importlib

    parser = argparse.ArgumentParser(prog="tdbn", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"tdbn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    inspect = sub.add_parser("inspect", help="print an HDF5 file's provenance, groups, datasets and attributes, "
                             "or a cell folder's artefacts with their paths (its cell.json)")
    inspect.add_argument("files", nargs="+", help="HDF5 files or cell folders (results/<experiment>, a study cell)")
    inspect.set_defaults(func=_run_inspect)

    cell = sub.add_parser("write-cell", help="write a cell folder's cell.json (the DAG's cell_json rule)")
    cell.add_argument("--record", type=section_argument, required=True, help="the record (JSON)")
    cell.add_argument("--output", required=True, help="results/<cell>/cell.json")
    cell.set_defaults(func=_run_write_cell)

    fetch = sub.add_parser("fetch", help="make sure a CMU file is present (download it if not) and check its SHA-256")
    fetch.add_argument("--output", required=True, help="where the file belongs, <cmu_root>/subjects/<SS>/<file>")
    fetch.add_argument("--url", required=True, help="where the CMU site serves it")
    fetch.add_argument("--sha256", required=True, help="the SHA-256 pinned in the config")
    fetch.set_defaults(func=_run_fetch)

    _add_stage(sub, "preprocess", "CMU clips -> data.h5 (+ the ASF copied beside it)",
               ("--root", {"required": True, "help": "CMU root"}),
               ("--skeleton", {"help": "where the ASF copy goes (default skeleton.asf beside --output)"}))
    data = ("--data", {"required": True, "help": "data.h5"})
    rbm = ("--rbm", {"required": True, "help": "rbm.h5"})
    # the visible CRBM (model: visible_crbm) has no rbm.h5 or hidden.h5
    tdbn_rbm = ("--rbm", {"help": "rbm.h5 (not for model: visible_crbm)"})
    tdbn_hidden = ("--hidden", {"help": "hidden.h5 (not for model: visible_crbm)"})
    crbm = ("--crbm", {"required": True, "help": "crbm.h5"})
    _add_stage(sub, "train-rbm", "data.h5 -> rbm.h5", data)
    _add_stage(sub, "encode", "data.h5 + rbm.h5 -> hidden.h5", data, rbm)
    # the TDBN with a visible autoregressive term (model: tdbn_ar) fits it against rbm.h5's reconstruction
    _add_stage(sub, "train-crbm", "data.h5 + hidden.h5 -> crbm.h5", data, tdbn_hidden,
               ("--rbm", {"help": "rbm.h5 (model: tdbn_ar only)"}))
    _add_stage(sub, "train-crbm2", "data.h5 + crbm.h5 -> crbm2.h5 (model: taylor_2layer)", data, crbm)
    crbm2 = ("--crbm2", {"help": "crbm2.h5 (model: taylor_2layer only)"})
    _add_stage(sub, "generate", "the model -> generated/<scenario>.h5", data, tdbn_rbm, tdbn_hidden, crbm, crbm2,
               ("--scenario", {"required": True, "help": "scenario name in the section"}))
    _add_stage(sub, "analyse", "data.h5 + generated/*.h5 -> metrics/*.csv (--output is the folder)", data,
               ("--generated", {"nargs": "+", "required": True, "help": "generated/<scenario>.h5 files"}),
               ("--asf", {"help": "the experiment's ASF skeleton (the root metrics of root: velocity)"}),
               ("--rbm", {"help": "rbm.h5, the bottom RBM's roundtrip (not for model: visible_crbm)"}))
    bench = sub.add_parser("bench", help="time training and generation; the last line is one JSON object with --json")
    bench.add_argument("--json", action="store_true", help="print the results as one JSON object, last")
    bench.add_argument("--repeats", type=int, default=5, help="repeats of each timing (the best is kept)")
    bench.add_argument("--config", default="config.yaml",
                       help="config whose walk experiment's generation and training settings the timings "
                            "use, and whose DAG is timed")
    bench.add_argument("--snakefile", default="Snakefile", help="the workflow whose DAG is timed")
    bench.add_argument("--output", help="also write the JSON object (with where and when) to this file, "
                                        "e.g. results/bench.json, which `snakemake docs` renders")
    bench.add_argument("--no-dag", action="store_true",
                       help="skip the timed DAG run (dag_s, jobs, light_job_median_s; a few minutes)")
    bench.set_defaults(func=_run_bench)

    study = sub.add_parser("study-tables", help="a study's cells -> claims.csv, summary.csv")
    study.add_argument("--config-json", type=section_argument, required=True, help="the whole config (JSON)")
    study.add_argument("--study", required=True, help="a name under studies:")
    study.add_argument("--output", required=True, help="folder: results/studies/<study>")
    study.set_defaults(func=_run_study_tables)

    figure = sub.add_parser("study-figure", help="a study's claims.csv -> claims.png")
    figure.add_argument("--config-json", type=section_argument, required=True, help="the whole config (JSON)")
    figure.add_argument("--study", required=True, help="a name under studies:")
    figure.add_argument("--claims", required=True, help="results/studies/<study>/claims.csv")
    figure.add_argument("--output", required=True, help="results/studies/<study>/claims.png")
    figure.set_defaults(func=_run_study_figure)

    # a stage command (defined above) needs none of these modules; an unknown one or none
    # (help, errors) lists them all
    every = command not in sub.choices and command not in _COMMAND_MODULES
    for name, (module, adder) in _COMMAND_MODULES.items():
        if every or command == name:
            getattr(importlib.import_module(f"tdbn.cli.{module}"), adder)(sub)
    return parser


def _run_bench(args: argparse.Namespace) -> int:
    from tdbn.cli import bench

    from tdbn.experiments.config import experiment_section, load_config

    config = load_config(args.config)
    walk = experiment_section(config, "walk")
    bench.main(json_output=args.json, repeats=args.repeats, gibbs_iterations=walk["generate"]["gibbs_iterations"],
               precision=walk["generate"]["precision"], training_precision=walk["rbm"]["precision"],
               walk=lambda: bench.load_walk(config), dag=None if args.no_dag else (args.snakefile, [args.config]),
               output=args.output)
    return 0


def _study_manifest(args: argparse.Namespace) -> list[dict]:
    """The cells of ``--study`` in ``--config-json``, or a ConfigError naming the study."""
    from tdbn.errors import ConfigError
    from tdbn.experiments.cells import study_manifest

    if args.study not in (args.config_json.get("studies") or {}):
        raise ConfigError(f"studies.{args.study}: no such study in the config")
    cells = study_manifest(args.config_json, args.study)
    print(f"study {args.study}: {len(cells)} cells", file=sys.stderr)
    return cells


def _run_study_tables(args: argparse.Namespace) -> int:
    from tdbn.measures.study_tables import write_tables

    write_tables(_study_manifest(args), args.config_json["studies"][args.study].get("variants") or {}, args.output)
    return 0


def _run_study_figure(args: argparse.Namespace) -> int:
    import pandas as pd

    from tdbn.render.claims import study_figure

    cells = _study_manifest(args)
    claims = pd.read_csv(args.claims, keep_default_na=True, dtype={"target": str})
    claims["target"] = claims["target"].fillna("")
    study_figure(claims, cells, args.config_json["studies"][args.study].get("variants") or {}, args.output)
    return 0


def _exit_on_sigterm(signum: int, frame) -> None:
    # scancel, timeout and Snakemake stop a stage with SIGTERM: leaving through SystemExit runs
    # the finally blocks of tdbn.files, so no temporary file is left beside the output
    raise SystemExit(128 + signum)


def main(argv: Sequence[str] | None = None) -> int:
    from tdbn.errors import user_errors

    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(words[0] if words and not words[0].startswith("-") else None)
    args = parser.parse_args(words)
    try:
        return int(args.func(args) or 0)
    except user_errors() as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
