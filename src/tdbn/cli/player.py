"""CLI handler for ``play``: the live player (see :mod:`tdbn.render.player`).

``tdbn.cli`` registers it with ``add_play(subparsers)``; it sets ``func`` so that
``args.func(args)`` runs :func:`run_play` and returns the exit status.

    python -m tdbn play --experiment three_motions [--results results] [--port 8765]
                        [--host 127.0.0.1] [--configfile config.yaml [OVERLAY ...]]
                        [--mode mean_field|stochastic] [--seed N]

``--port 0`` picks a free port. The URL is printed on stdout as the line
``tdbn play: serving <experiment> at http://HOST:PORT/``; Ctrl-C stops the server.
Until ``tdbn.cli`` has it, ``python -m tdbn.cli.player ...`` runs the same command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["add_play", "run_play", "main"]


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--experiment", required=True, help="walk, walk_run or three_motions (a config experiment)")
    p.add_argument("--results", default="results", help="folder holding <experiment>/{data,hidden,rbm,crbm}.h5 "
                   "(default results)")
    p.add_argument("--host", default="127.0.0.1", help="loopback address to serve on: 127.0.0.1 (default), "
                   "::1 or localhost; other hosts are refused")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: pick a free one)")
    p.add_argument("--configfile", nargs="+", metavar="YAML",
                   help="config and overlays, as given to snakemake (default ./config.yaml, else the repository's)")
    p.add_argument("--mode", choices=("mean_field", "stochastic"), help="generation mode (default the config's)")
    p.add_argument("--seed", type=int, help="seed of stochastic mode (default the config's)")
    p.add_argument("--max-sessions", type=int, default=8, help="pages served at once (default 8)")
    p.add_argument("--verbose", action="store_true", help="log every request on stderr")


def add_play(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "play",
        help="serve a live player: a stick figure generated in real time, the next motion chosen by buttons",
        description="Serve a page on the loopback address that draws motion generated live by the "
        "trained model at the model rate; buttons (and for a gait experiment a slider for g) choose "
        "the control of the next frame. One generator per page.",
    )
    _add_arguments(p)
    p.set_defaults(func=run_play, _parser=p)
    return p


def run_play(args: argparse.Namespace) -> int:
    from threadpoolctl import threadpool_limits

    from tdbn.render.player import PlayerError, PlayerModel, PlayerServer, check_loopback

    try:
        check_loopback(args.host)  # refuse before loading anything
        if not 0 <= args.port <= 65535:
            raise PlayerError(f"--port {args.port}: give 0..65535")
        model = PlayerModel.load(args.experiment, args.results, args.configfile,
                                 mode=args.mode, seed=args.seed)
        server = PlayerServer(model, args.host, args.port, max_sessions=args.max_sessions, verbose=args.verbose)
    except PlayerError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the port is taken, ...
        print(f"error: cannot serve on {args.host}:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    for warning in model.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    controls = ", ".join(model.motions) or "none"
    print(f"tdbn play: serving {model.experiment} at {server.url} (controls: {controls}; "
          f"{model.fps:g} fps; Ctrl-C stops)", flush=True)
    try:
        # One BLAS thread: the per-frame products are small, and several pages share 2 cores.
        with threadpool_limits(1, "blas"):
            server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        print("tdbn play: stopped", file=sys.stderr)
    finally:
        server.stopping.set()
        server.server_close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tdbn.cli.player``: the ``play`` command on its own."""
    from tdbn.errors import user_errors

    parser = argparse.ArgumentParser(prog="tdbn play", description="Serve the live player (see tdbn.render.player).")
    _add_arguments(parser)
    parser.set_defaults(_parser=parser)
    args = parser.parse_args(argv)
    try:
        return run_play(args)
    except user_errors() as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
