"""Golden-image regression tests of every figure of chapter 5.

The figures are rendered by ``tdbn.render.figures.make_figures`` from the small committed
fixtures under ``tests/fixtures/`` (cut from a real pipeline run by
``tests/fixtures/make_fixtures.py``) and compared with ``tests/golden/<name>.png`` by
``matplotlib.testing.compare.compare_images`` at :data:`TOL`. On a mismatch the
rendered image and the difference image are left in ``tests/golden/failed/``
(git-ignored) and the message names both.

Regenerate the goldens (after a deliberate change of a figure, see tests/README.md):

    TDBN_REGENERATE_GOLDEN=1 pytest tests/test_figures_golden.py

The second half proves the comparison is tight enough: every line drawn 1.5x
thicker, one colour changed, or one data value changed each make it fail; and the
rendering is byte-stable (twice in one process, in a second process, whatever the
global rcParams say).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from matplotlib.testing.compare import compare_images
from matplotlib.testing.exceptions import ImageComparisonFailure

from tdbn.cli import figures as figure_commands
from tdbn.render import figures, plots
from tdbn.artifacts import Artifact
from tdbn.measures.metrics import Experiment

HERE = Path(__file__).resolve().parent
FIXTURES = HERE / "fixtures"
GOLDEN = HERE / "golden"
FAILED = GOLDEN / "failed"
REGENERATE = os.environ.get("TDBN_REGENERATE_GOLDEN") == "1"
REGENERATE_COMMAND = "TDBN_REGENERATE_GOLDEN=1 pytest tests/test_figures_golden.py"

# RMS of the pixel difference (0-255 scale) above which two images differ. The
# renders are byte-identical run to run, so this only absorbs freetype/zlib noise;
# the perturbation tests below show each deliberate change lands far above it.
TOL = 0.2

EXPERIMENTS = ("walk", "walk_run", "three_motions")
NAMES = [spec.name for spec in figures.FIGURES]
EXPERIMENT_OF = {
    "fig5_1": "walk", "fig5_2": "walk", "fig5_3": "walk", "fig5_4": "walk",
    "fig5_5": "walk_run", "fig5_6": "walk_run", "fig5_7": "walk_run", "fig5_8": "walk_run",
    "fig5_9": "three_motions", "fig5_10": "three_motions",
}
# one colour each figure uses, for the changed-colour test
COLOUR_OF = {
    "fig5_1": "left", "fig5_2": "start", "fig5_3": "right", "fig5_4": "left", "fig5_5": "level",
    "fig5_6": "up", "fig5_7": "run", "fig5_8": "walk", "fig5_9": "bend", "fig5_10": "run",
}


# ----------------------------------------------------------------------------
# Fixtures and helpers
# ----------------------------------------------------------------------------
def _experiment(name: str) -> Experiment:
    folder = FIXTURES / name
    return Experiment.load(folder / "data.h5", sorted((folder / "generated").glob("*.h5")))


@pytest.fixture(scope="module")
def contexts(skeleton) -> dict[str, figures.FigureContext]:
    return {name: figures.FigureContext(_experiment(name), skeleton) for name in EXPERIMENTS}


@pytest.fixture(scope="module")
def rendered(subject2_asf, tmp_path_factory) -> dict[str, Path]:
    """Every figure, written by make_figures from the fixtures (the pipeline's path)."""
    out = tmp_path_factory.mktemp("figures")
    paths: dict[str, Path] = {}
    for name in EXPERIMENTS:
        for path in figures.make_figures(FIXTURES / name, subject2_asf, out / name):
            paths[path.stem] = path
    return paths


def _compare(golden: Path, png: bytes, name: str, workdir: Path, keep_failure: bool) -> dict | None:
    """None if ``png`` matches ``golden`` within TOL, else compare_images' dict (rms,
    actual, diff); with ``keep_failure`` the actual and diff images go to FAILED."""
    actual = workdir / f"{name}.png"
    actual.write_bytes(png)
    try:
        result = compare_images(str(golden), str(actual), tol=TOL, in_decorator=True)
    except ImageComparisonFailure as exc:  # different size
        result = {"rms": float("inf"), "actual": str(actual), "diff": None, "message": str(exc)}
    if result is not None and keep_failure:
        FAILED.mkdir(parents=True, exist_ok=True)
        result["actual"] = str(shutil.copyfile(actual, FAILED / actual.name))
        if result.get("diff"):
            result["diff"] = str(shutil.copyfile(result["diff"], FAILED / Path(result["diff"]).name))
    return result


def _render(ctx: figures.FigureContext, name: str) -> bytes:
    return plots.render_png(figures.build_figure(ctx, name), ctx.style)


def _restyled(ctx: figures.FigureContext, style: plots.Style) -> figures.FigureContext:
    return dataclasses.replace(ctx, style=style)


def _with_angle(ctx: figures.FigureContext, scenario: str, index: tuple, delta) -> figures.FigureContext:
    """The context with ``angles[index] += delta`` (degrees) in one generated scenario."""
    exp = ctx.exp
    artifact = exp.generated[scenario]
    angles = artifact["angles"].copy()
    angles[index] += delta
    changed = Artifact(artifact.path, {**artifact.datasets, "angles": angles}, dict(artifact.attrs))
    return dataclasses.replace(ctx, exp=Experiment(exp.data, {**exp.generated, scenario: changed}))


def _assert_differs(ctx: figures.FigureContext, name: str, tmp_path: Path, what: str) -> float:
    result = _compare(GOLDEN / f"{name}.png", _render(ctx, name), name, tmp_path, keep_failure=False)
    assert result is not None, f"{name}: {what} is not caught at tol={TOL}"
    assert result["rms"] > TOL
    return float(result["rms"])


# ----------------------------------------------------------------------------
# The goldens
# ----------------------------------------------------------------------------
def test_fixtures_render_every_figure(rendered):
    assert sorted(rendered) == sorted(NAMES)
    assert set(EXPERIMENT_OF) == set(NAMES) == set(COLOUR_OF)


@pytest.mark.parametrize("name", NAMES)
def test_figure_matches_golden(name, rendered, tmp_path):
    golden = GOLDEN / f"{name}.png"
    if REGENERATE:
        GOLDEN.mkdir(exist_ok=True)
        shutil.copyfile(rendered[name], golden)
        return
    assert golden.is_file(), f"{name}: no golden image {golden}; create it with {REGENERATE_COMMAND}"
    result = _compare(golden, rendered[name].read_bytes(), name, tmp_path, keep_failure=True)
    if result is not None:
        pytest.fail(
            f"{name} differs from its golden image {golden.relative_to(HERE.parent)}: "
            f"RMS {result['rms']:.3f} > tol {TOL}. {result.get('message', '')}\n"
            f"  rendered: {result['actual']}\n  difference: {result['diff']}\n"
            f"If the change is intended, regenerate with {REGENERATE_COMMAND}",
            pytrace=False,
        )


def test_every_golden_belongs_to_a_figure():
    names = {p.stem for p in GOLDEN.glob("*.png")}
    assert names == set(NAMES), f"stray or missing goldens: {sorted(names ^ set(NAMES))}"


def test_fixtures_stay_small():
    total = sum(p.stat().st_size for p in FIXTURES.rglob("*.h5"))
    assert total < 450 * 1024, f"fixtures are {total / 1024:.0f} kB"


# ----------------------------------------------------------------------------
# Tight enough: each deliberate change fails the comparison
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_thicker_lines_fail(name, contexts, tmp_path):
    ctx = _restyled(contexts[EXPERIMENT_OF[name]], dataclasses.replace(plots.STYLE, linewidth_scale=1.5))
    _assert_differs(ctx, name, tmp_path, "every line 1.5x thicker")


@pytest.mark.parametrize("name", NAMES)
def test_one_colour_changed_fails(name, contexts, tmp_path):
    colour = COLOUR_OF[name]
    ctx = _restyled(contexts[EXPERIMENT_OF[name]], plots.STYLE.recolor(**{colour: "#9467bd"}))
    _assert_differs(ctx, name, tmp_path, f"colour {colour!r} changed")


# One data value per figure: a joint angle of one drawn stick figure or of one curve
# sample (degrees), or one frame of one path moved by 0.2 along PC 1 ("pc1": the
# frame's angles change by 0.2 * std * the first principal axis), about 1 % of the
# axis range; for fig5_8 the frame is the top of one bar (its run's highest PC 1).
DATA_CHANGES = {
    "fig5_1": ("walk_long", 0, 60, "ltibia.rx", 10.0),
    "fig5_2": ("perturbed", 3, 8, "pc1", 0.2),  # before the run reaches the cycle, drawn over it
    "fig5_3": ("left_leg_shift", 0, 110, "ltibia.rx", 10.0),
    "fig5_4": ("left_leg_shift", 0, 150, "lfemur.rx", 3.0),
    "fig5_5": ("walk_to_run", 0, 130, "rtibia.rx", 10.0),
    "fig5_6": ("ramp_up", 0, 200, "pc1", 0.2),
    "fig5_7": ("walk_to_run", 0, 60, "pc1", 0.2),
    "fig5_8": ("bifurcation_sweep", 4, "top", "pc1", 0.2),
    "fig5_9": ("bend_complete", 0, 180, "ltibia.rx", 10.0),
    "fig5_10": ("bend_complete", 0, 160, "pc1", 0.2),
}


@pytest.mark.parametrize("name", NAMES)
def test_one_data_value_changed_fails(name, contexts, tmp_path):
    ctx = contexts[EXPERIMENT_OF[name]]
    scenario, run, frame, channel, delta = DATA_CHANGES[name]
    if frame == "top":
        frame = int(np.argmax(ctx.project(ctx.exp.normalized(scenario)[run])[:, 0]))
    if channel == "pc1":
        direction = ctx.sign[0] * ctx.pca.components_[0] * ctx.exp.std
        changed = _with_angle(ctx, scenario, (run, frame), delta * direction)
    else:
        changed = _with_angle(ctx, scenario, (run, frame, ctx.exp.channel(channel)), delta)
    _assert_differs(changed, name, tmp_path, f"{scenario}[{run}, {frame}, {channel}] + {delta}")


# ----------------------------------------------------------------------------
# Byte-stable
# ----------------------------------------------------------------------------
def test_render_is_byte_stable_in_process(rendered, contexts):
    for name in NAMES:
        again = _render(contexts[EXPERIMENT_OF[name]], name)
        assert again == rendered[name].read_bytes(), f"{name}: two renders differ"


def test_render_ignores_global_rcparams(rendered, contexts):
    hostile = {"lines.linewidth": 4.0, "font.size": 20, "axes.prop_cycle": matplotlib.cycler(color=["r"]),
               "text.hinting": "force_autohint", "figure.dpi": 72, "savefig.dpi": 300, "font.family": "serif"}
    with matplotlib.rc_context(hostile):
        for name in ("fig5_4", "fig5_9"):
            assert _render(contexts[EXPERIMENT_OF[name]], name) == rendered[name].read_bytes(), name


def test_render_is_byte_stable_across_processes(rendered, subject2_asf, tmp_path):
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from tdbn.render import figures, plots
        from tdbn.motion.acclaim import read_asf
        from tdbn.measures.metrics import Experiment
        folder = Path({str(FIXTURES / 'walk')!r})
        exp = Experiment.load(folder / "data.h5", sorted((folder / "generated").glob("*.h5")))
        ctx = figures.FigureContext(exp, read_asf({str(subject2_asf)!r}))
        for name in ("fig5_1", "fig5_4"):
            plots.save_figure(figures.build_figure(ctx, name), Path(sys.argv[1]) / (name + ".png"))
    """)
    subprocess.run([sys.executable, "-c", script, str(tmp_path)], check=True, capture_output=True, timeout=120)
    for name in ("fig5_1", "fig5_4"):
        assert (tmp_path / f"{name}.png").read_bytes() == rendered[name].read_bytes(), name


def test_save_figure_is_atomic_and_same_bytes(contexts, tmp_path):
    ctx = contexts["walk"]
    fig = figures.build_figure(ctx, "fig5_4")
    target = tmp_path / "out" / "fig5_4.png"
    target.parent.mkdir()
    target.write_bytes(b"old")
    assert plots.save_figure(fig, target) == target
    assert target.read_bytes() == plots.render_png(fig)
    assert sorted(p.name for p in target.parent.iterdir()) == ["fig5_4.png"]


# ----------------------------------------------------------------------------
# The command
# ----------------------------------------------------------------------------
def test_figures_command(subject2_asf, rendered, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    figure_commands.add_figures(parser.add_subparsers(dest="command"))
    folder = FIXTURES / "three_motions"
    args = parser.parse_args(["figures", "--data", str(folder / "data.h5"), "--generated",
                              *map(str, sorted((folder / "generated").glob("*.h5"))),
                              "--asf", str(subject2_asf), "--output", str(tmp_path)])
    assert args.func(args) == 0
    assert capsys.readouterr().out.split() == [str(tmp_path / "fig5_9.png"), str(tmp_path / "fig5_10.png")]
    for name in ("fig5_9", "fig5_10"):
        assert (tmp_path / f"{name}.png").read_bytes() == rendered[name].read_bytes()


def test_figure_names_follow_the_scenarios():
    assert figures.figure_names(["walk_long", "perturbed", "left_leg_shift"]) == ["fig5_1", "fig5_2", "fig5_3",
                                                                                  "fig5_4"]
    assert figures.figure_names(["ramp_up"]) == []
    assert figures.figure_names(["ramp_up", "ramp_down", "bend_complete"]) == ["fig5_6"]
