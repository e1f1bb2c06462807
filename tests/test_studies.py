"""Tests of the studies: cells (tdbn.experiments.studies, .cells), bad studies, shared artefacts, the tables."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from tdbn.experiments.config import ConfigError, load_config
from tdbn.experiments.cells import artefact_owners, stage_keys
from tdbn.experiments.studies import all_sections, check_unique_variants
from tdbn.measures.study_tables import FILL_COLUMNS, claims_table, cost_rows, fill_table, summary_table

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def config():
    return load_config(REPO / "config.yaml")


def _study(config, **spec):
    config = copy.deepcopy(config)
    config["studies"] = {"mine": {"experiments": ["walk"], "seeds": [0, 1], **spec}}
    return config


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"experiments": ["wlak"]}, "studies.mine key experiments: no such experiment 'wlak'"),
        ({"variants": {"deep": {"crbm.depth": 2}}}, "studies.mine variant deep key crbm.depth: no such key"),
        ({"variants": {"deep": {"crbm": {"order": 2}}}}, "studies.mine variant deep key crbm"),
        ({"variants": {"neg": {"crbm.order": 0}}}, "studies.mine variant neg key crbm.order: "
                                                   "config key experiments.walk.crbm.order"),
        ({"variants": {"mask": {"rbm.mask": "sparse"}}}, "studies.mine variant mask key rbm.mask: "),
        ({"seeds": []}, "studies.mine key seeds: no seeds"),
        ({"variants": {"shipped": {"crbm.order": 2}}}, "studies.mine variant shipped"),
    ],
)
def test_a_bad_study_names_study_variant_and_key(config, spec, message):
    with pytest.raises(ConfigError) as error:
        all_sections(_study(config, **spec))
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_two_variants_with_one_name_fail(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("studies:\n  mine:\n    variants:\n      a: {crbm.order: 2}\n      b: {}\n"
                    "      a: {crbm.order: 6}\n")
    with pytest.raises(ConfigError, match=r"studies.mine variant a key variants: two variants named 'a' "
                                          r"\(.*mine.yaml, line 6\)"):
        check_unique_variants([path])
    check_unique_variants([REPO / "config.yaml"])


def test_cells_apply_overrides_seeds_and_labels(config):
    sections = all_sections(_study(config, variants={"order6": {"crbm.order": 6},
                                                      "dense": {"rbm.mask": "dense"}}))
    cell = sections["studies/mine/order6/seed1/walk"]
    assert cell["crbm"]["order"] == 6 and cell["seed"] == 1
    assert cell["crbm"]["hidden"] == config["defaults"]["crbm"]["hidden"]  # defaults still apply
    assert cell["cell"] == {"study": "mine", "variant": "order6", "overrides": {"crbm.order": 6}}
    assert sections["studies/mine/dense/seed0/walk"]["rbm"]["mask"] == "dense"
    assert sections["studies/mine/shipped/seed0/walk"]["cell"]["overrides"] == {}


def test_no_work_done_twice(config):
    sections = all_sections(config)
    owners = artefact_owners(sections)
    # shipped at the config's seed 0 is the default DAG's experiment, every artefact of it
    for experiment in ("walk", "walk_run", "three_motions"):
        assert set(owners[f"studies/robustness/shipped/seed0/{experiment}"].values()) == {experiment}
    # data.h5 does not depend on the seed; the models do
    seed3 = owners["studies/robustness/shipped/seed3/walk"]
    assert seed3["data.h5"] == "walk"
    assert seed3["rbm.h5"] == seed3["crbm.h5"] == seed3["metrics"] == "studies/robustness/shipped/seed3/walk"
    # the control-unit study: each size at seed 0 has its own data (the control columns) and
    # CRBM, and shares walk_run's RBM (it sees the angles, not the control)
    units5 = owners["studies/control_units/units5/seed0/walk_run"]
    assert units5["data.h5"] == units5["crbm.h5"] == "studies/control_units/units5/seed0/walk_run"
    assert units5["rbm.h5"] == units5["hidden.h5"] == "walk_run"
    assert sections["studies/control_units/units50/seed2/walk_run"]["crbm"]["hidden"] == 50
    assert owners["studies/control_units/units5/seed3/walk_run"]["data.h5"] == units5["data.h5"]
    # the onset study changes generation only: every variant generates from the shipped models
    # (the robustness study's, seeds 0-9)
    for seed, owner in ((0, "three_motions"), (3, "studies/robustness/shipped/seed3/three_motions"),
                        (7, "studies/robustness/shipped/seed7/three_motions")):
        for variant in ("step", "onset_0s5", "onset_1s5", "onset_2s"):
            cell = owners[f"studies/onset/{variant}/seed{seed}/three_motions"]
            assert cell["rbm.h5"] == cell["crbm.h5"] == owner
            # onset_0s5 is the shipped onset: its motions are the shipped cell's, not made again
            own = owner if variant == "onset_0s5" else f"studies/onset/{variant}/seed{seed}/three_motions"
            assert cell["generated/bend_complete.h5"] == own
    # a visible CRBM has no RBM, and its CRBM is its own; the two-layer model adds a second
    # CRBM; the TDBN with a visible autoregressive term shares the TDBN's RBM, not its CRBM
    visible = owners["studies/baselines/visible_crbm/seed0/walk"]
    assert "rbm.h5" not in visible and visible["crbm.h5"] == "studies/baselines/visible_crbm/seed0/walk"
    two = owners["studies/baselines/taylor_2layer/seed0/walk_run"]
    assert two["crbm2.h5"] == two["crbm.h5"] == "studies/baselines/taylor_2layer/seed0/walk_run"
    # its control is one input unit: the data of the control_units study's one-unit variant
    assert two["data.h5"] == owners["studies/control_units/units1/seed0/walk_run"]["data.h5"]
    ar = owners["studies/baselines/tdbn_ar/seed0/walk"]
    assert ar["rbm.h5"] == "walk" and ar["crbm.h5"] == "studies/baselines/tdbn_ar/seed0/walk"
    # changing any setting that makes an artefact changes its key
    walk = sections["walk"]
    keys = stage_keys(walk)
    changed = copy.deepcopy(walk)
    changed["generate"]["gibbs_iterations"] = 2
    other = stage_keys(changed)
    assert other["crbm.h5"] == keys["crbm.h5"] and other["generated/walk_long.h5"] != keys["generated/walk_long.h5"]
    # the root's motion learned as visibles (walk_root) is other data, so every artefact is its own
    assert all(owner == "walk_root" for owner in owners["walk_root"].values())
    rooted = copy.deepcopy(walk)
    rooted["root"] = "velocity"
    assert all(stage_keys(rooted)[name] != key for name, key in keys.items())


def test_tables_hold_every_row_and_summarise_seeds(tmp_path):
    cells = []
    for seed, (value, ok) in enumerate([(0.9, True), (1.3, False), (1.0, True)]):
        path = tmp_path / f"summary{seed}.csv"
        pd.DataFrame({"metric": ["ratio", "period_s"], "value": [value, 1.1 + seed],
                      "target": ["within 10% of 1", None], "ok": [ok, None]}).to_csv(path, index=False)
        cells.append({"study": "s", "variant": "shipped", "seed": seed, "experiment": "walk", "summary": path})
    claims = claims_table(cells)
    assert list(claims.columns) == ["study", "variant", "seed", "experiment", "metric", "value", "target", "ok",
                                    "group"]
    assert set(claims["group"]) == {"claims"}  # a summary without the column: all claims
    assert len(claims) == 6
    summary = summary_table(claims)
    assert len(summary) == 1  # only the metric with a target
    row = summary.iloc[0]
    assert row["n_seeds"] == 3 and row["pass_rate"] == pytest.approx(2 / 3)
    assert row["mean"] == pytest.approx(16 / 15) and row["std"] == pytest.approx(pd.Series([0.9, 1.3, 1.0]).std())
    assert (row["min"], row["max"]) == (0.9, 1.3)


def test_the_fidelity_group_counts_apart_from_the_claims(tmp_path):
    path = tmp_path / "summary.csv"
    pd.DataFrame({"metric": ["ratio", "leap", "npss_walk_long", "periodic_amplitude_ratio_min_walk_long"],
                  "value": [1.0, 2.0, 3.0, 0.5], "target": ["within 10% of 1", "<= 1.5", None, ">= 0.8"],
                  "ok": [True, False, None, False],
                  "group": ["claims", "claims", "fidelity", "fidelity"]}).to_csv(path, index=False)
    cell = {"study": "s", "variant": "shipped", "seed": 0, "experiment": "walk", "summary": path,
            "train_benchmarks": [], "generate_benchmarks": []}
    claims = claims_table([cell])
    summary = summary_table(claims).set_index("metric")
    assert summary.loc["periodic_amplitude_ratio_min_walk_long", "group"] == "fidelity"
    assert summary.loc["leap", "group"] == "claims"
    # every fidelity measure is summarised, a pass rate only where it has a target
    assert summary.loc["npss_walk_long", "mean"] == 3.0 and np.isnan(summary.loc["npss_walk_long", "pass_rate"])
    assert summary.loc["periodic_amplitude_ratio_min_walk_long", "pass_rate"] == 0.0
    costs = cost_rows(claims, [cell]).set_index("metric")
    assert costs.loc["claims_pass_rate", "mean"] == pytest.approx(0.5)  # 1 of the 2 claims, the fidelity row apart
    assert costs.loc["fidelity_pass_rate", "mean"] == pytest.approx(0.0)
    assert set(costs["group"]) == {"cost"}



def test_the_fill_table_labels_every_filling_cells_rows(tmp_path):
    """fill.csv: each part and method of every cell that fills in, as its fill/metrics.csv has them;
    a cell without fill-in adds nothing, and a study without any has the header alone."""
    cells = []
    for seed, rms in enumerate([8.0, 8.5]):
        path = tmp_path / f"fill{seed}.csv"
        pd.DataFrame({"part": ["right_leg", "right_leg"], "method": ["tdbn", "nearest"], "rms_degrees": [rms, 6.46],
                      "cumulative_error": [38.0, 34.0], "frames": [60, 60], "channels": [7, 7],
                      "from_frame": [40, 40]}).to_csv(path, index=False)
        cells.append({"study": "s", "variant": "shipped", "seed": seed, "experiment": "walk", "fill": path})
    cells.append({"study": "s", "variant": "shipped", "seed": 0, "experiment": "walk_run", "fill": None})
    table = fill_table(cells)
    assert list(table.columns) == FILL_COLUMNS and len(table) == 4
    tdbn = table[table["method"] == "tdbn"]
    assert list(tdbn["seed"]) == [0, 1] and list(tdbn["rms_degrees"]) == [8.0, 8.5]
    assert set(table["experiment"]) == {"walk"}
    empty = fill_table(cells[2:])
    assert list(empty.columns) == FILL_COLUMNS and empty.empty

@pytest.mark.slow
def test_snakemake_stops_at_dag_start_on_a_bad_study(tmp_path, cmu_root):
    overlay = tmp_path / "bad.yaml"
    overlay.write_text(yaml.safe_dump({"studies": {"ablations": {"variants": {"order0": {"crbm.order": 0}}}}}))
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path),
         "--configfile", str(REPO / "config.yaml"), str(overlay)],
        capture_output=True, text=True, env={**os.environ, "TDBN_CMU_ROOT": str(cmu_root)}, timeout=300,
    )
    assert result.returncode != 0
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines[-1].startswith("error: studies.ablations variant order0 key crbm.order:"), result.stderr[-2000:]
    assert not (tmp_path / "results").exists()


@pytest.mark.slow
def test_ablations_study_on_the_smoke_overlay(tmp_path, cmu_root):
    """CI's run of `snakemake study_ablations` (smoke overlay, walk, seeds 0 and 1)."""
    from tdbn import artifacts
    from test_pipeline import snakemake

    overlay = REPO / "tests" / "config" / "studies_smoke.yaml"
    # about 110 short jobs: 2 minutes on an idle 2-core machine, far longer on a loaded one
    result = snakemake(tmp_path, cmu_root, "study_ablations", "results/walk/metrics", overlays=(overlay,),
                       timeout=3600)
    study = tmp_path / "results" / "studies" / "ablations"
    claims = pd.read_csv(study / "claims.csv", dtype={"target": str})
    variants = {"shipped", "dense", "order1", "order2", "order6", "hidden_per_part10", "hidden_per_part60"}
    assert set(claims["variant"]) == variants
    cells = claims.groupby(["variant", "seed", "experiment"]).size()
    assert len(cells) == 14 and cells.nunique() == 1  # every cell, every row of its summary
    # seed 0 of shipped is the default DAG's experiment, exactly
    default = pd.read_csv(tmp_path / "results/walk/metrics/summary.csv", dtype={"target": str})
    shipped0 = claims[(claims["variant"] == "shipped") & (claims["seed"] == 0)].reset_index(drop=True)
    pd.testing.assert_frame_equal(shipped0[["metric", "value", "target", "ok", "group"]].astype(str),
                                  default.astype(str))
    shipped1 = claims[(claims["variant"] == "shipped") & (claims["seed"] == 1)]
    assert not (shipped1["value"].to_numpy() == shipped0["value"].to_numpy()).all()  # seeds differ
    summary = pd.read_csv(study / "summary.csv")
    for metric in ("training_s", "generation_frames_per_s", "claims_pass_rate"):
        assert set(summary.loc[summary["metric"] == metric, "variant"]) == variants
    assert (study / "claims.png").stat().st_size > 10_000
    # a cell's artefacts record it
    crbm = artifacts.read_artifact(tmp_path / "results/studies/ablations/order2/seed1/walk/crbm.h5", "crbm")
    assert (crbm.attrs["study"], crbm.attrs["variant"]) == ("ablations", "order2")
    # no work done twice: one data.h5, one model per seed and variant; shipped/seed0 is the
    # default DAG's cell, so its folder holds only its cell.json, which says where that is
    assert len(list((tmp_path / "results").rglob("data.h5"))) == 1
    shipped0 = study / "shipped" / "seed0" / "walk"
    assert [p.name for p in shipped0.iterdir()] == ["cell.json"]
    listed = artifacts.cell_artefacts(shipped0)
    assert listed["crbm.h5"] == tmp_path / "results/walk/crbm.h5"
    assert listed["metrics/summary.csv"] == tmp_path / "results/walk/metrics/summary.csv"
    # every cell folder has its cell.json, and a seed's own model is where it says
    for seed_cell in study.glob("*/seed*/walk"):
        record = artifacts.read_cell(seed_cell)
        assert (record["study"], record["experiment"]) == ("ablations", "walk")
        assert all(path.exists() for name, path in artifacts.cell_artefacts(seed_cell).items()
                   if name in ("data.h5", "crbm.h5", "metrics/summary.csv")), seed_cell
    # one RBM per seed and RBM setting (shipped, dense, hidden_per_part10, 60): the orders share it
    assert len(list((tmp_path / "results").rglob("rbm.h5"))) == 8
    dense = artifacts.read_artifact(tmp_path / "results/studies/ablations/dense/seed0/walk/rbm.h5", "rbm")
    assert dense["mask"].all() and dense.attrs["overrides"] == '{"rbm.mask": "dense"}'
    assert result.returncode == 0
