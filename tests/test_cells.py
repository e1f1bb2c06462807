"""Cell folders a person can open: cell.json, `python -m tdbn inspect <cell folder>`, and the
artefacts found through it (tdbn.experiments.cells, tdbn.artifacts)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tdbn import artifacts
from tdbn.experiments.cells import FILL_TABLE, artefact_owners, cell_record
from tdbn.experiments.config import load_config
from tdbn.experiments.studies import all_sections
from tdbn.models.trained import experiment_paths

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sections():
    return all_sections(load_config(REPO / "config.yaml"))


@pytest.fixture(scope="module")
def owners(sections):
    return artefact_owners(sections)


def test_a_default_experiment_is_the_shipped_cell_of_no_study(sections, owners):
    record = cell_record("walk", sections["walk"], owners, ["figures/fig5_1.png"])
    assert (record["study"], record["variant"], record["seed"], record["experiment"], record["overrides"]) == (
        None, "shipped", 0, "walk", {})
    assert record["folder"] == "results/walk"
    listed = record["artefacts"]
    assert listed["data.h5"] == "results/walk/data.h5" and listed["skeleton.asf"] == "results/walk/skeleton.asf"
    assert listed["metrics/summary.csv"] == "results/walk/metrics/summary.csv"
    assert listed["generated/walk_long.h5"] == "results/walk/generated/walk_long.h5"
    assert listed[FILL_TABLE] == "results/walk/fill/metrics.csv"
    assert listed["figures/fig5_1.png"] == "results/walk/figures/fig5_1.png"


def test_a_study_cell_lists_where_its_shared_artefacts_live(sections, owners):
    cell = "studies/robustness/shipped/seed1/walk"
    record = cell_record(cell, sections[cell], owners)
    assert (record["study"], record["variant"], record["seed"], record["experiment"]) == (
        "robustness", "shipped", 1, "walk")
    listed = record["artefacts"]
    assert listed["data.h5"] == "results/walk/data.h5"  # the data does not depend on the seed
    assert listed["crbm.h5"] == f"results/{cell}/crbm.h5"
    # the nearest-neighbour fill reads only data.h5: the seed-0 cell's file serves every seed
    assert listed["fill/right_leg/nearest.h5"] == "results/walk/fill/right_leg/nearest.h5"
    assert listed["fill/right_leg/tdbn.h5"] == f"results/{cell}/fill/right_leg/tdbn.h5"
    ablation = "studies/ablations/order6/seed0/walk"
    assert cell_record(ablation, sections[ablation], owners)["overrides"] == {"crbm.order": 6}
    # a visible CRBM's cell fills in with the baselines, not with a TDBN it does not have
    visible = "studies/baselines/visible_crbm/seed0/walk"
    listed = cell_record(visible, sections[visible], owners)["artefacts"]
    assert "fill/right_leg/tdbn.h5" not in listed and "fill/right_leg/nearest.h5" in listed


def _project(tmp_path, sections, owners, cell):
    """A project folder holding ``cell``'s cell.json and empty files for its model artefacts."""
    record = cell_record(cell, sections[cell], owners)
    folder = tmp_path / record["folder"]
    folder.mkdir(parents=True)
    artifacts.write_cell(folder / artifacts.CELL_FILE, record)
    for name in ("data.h5", "rbm.h5", "hidden.h5", "crbm.h5"):
        if name not in record["artefacts"]:
            continue
        path = tmp_path / record["artefacts"][name]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"")
    return folder, record


def test_the_artefacts_of_a_cell_folder_are_found_through_its_cell_json(tmp_path, sections, owners):
    cell = "studies/robustness/shipped/seed1/walk"
    folder, record = _project(tmp_path, sections, owners, cell)
    paths = artifacts.cell_artefacts(folder)
    assert paths["data.h5"] == tmp_path / "results/walk/data.h5"
    assert experiment_paths(folder) == {name: tmp_path / record["artefacts"][f"{name}.h5"]
                                        for name in ("data", "hidden", "rbm", "crbm")}
    # a visible CRBM's cell lists no rbm.h5
    visible = "studies/baselines/visible_crbm/seed0/walk"
    folder, _ = _project(tmp_path, sections, owners, visible)
    assert set(experiment_paths(folder)) == {"data", "crbm"}
    # without a cell.json the folder holds its artefacts itself
    assert artifacts.cell_artefacts(tmp_path) is None
    assert experiment_paths(tmp_path)["crbm"] == tmp_path / "crbm.h5"


def test_inspect_lists_a_cell_folders_artefacts(tmp_path, sections, owners):
    cell = "studies/robustness/shipped/seed1/walk"
    folder, record = _project(tmp_path, sections, owners, cell)
    result = subprocess.run([sys.executable, "-m", "tdbn", "inspect", str(folder)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "  study: \"robustness\"" in lines and "  seed: 1" in lines
    data = next(line for line in lines if line.split()[:1] == ["data.h5"])
    assert data.split()[1] == "results/walk/data.h5" and "not built" not in data
    generated = next(line for line in lines if line.split()[:1] == ["generated/walk_long.h5"])
    assert generated.split()[1] == f"results/{cell}/generated/walk_long.h5" and generated.endswith("(not built)")
    # a folder without cell.json, and a path that is nothing, are one line each
    for path, message in ((tmp_path, "no cell.json"), (tmp_path / "nothing", "no such file or cell folder")):
        result = subprocess.run([sys.executable, "-m", "tdbn", "inspect", str(path)], capture_output=True, text=True)
        assert result.returncode == 1 and message in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_a_broken_cell_json_is_one_clear_error(tmp_path):
    (tmp_path / artifacts.CELL_FILE).write_text(json.dumps({"study": None}))
    with pytest.raises(artifacts.ArtifactError, match=r"cell.json: not a cell record .*rebuild it"):
        artifacts.cell_artefacts(tmp_path)


def test_a_relative_cell_folder_gives_relative_paths(tmp_path, monkeypatch, sections, owners):
    """As the pipeline runs from the project root: the artefacts' recorded inputs stay relative."""
    _project(tmp_path, sections, owners, "walk")
    monkeypatch.chdir(tmp_path)
    assert artifacts.cell_artefacts("results/walk")["data.h5"] == Path("results/walk/data.h5")
    assert experiment_paths("results/walk")["crbm"] == Path("results/walk/crbm.h5")
    monkeypatch.chdir(tmp_path / "results")
    assert artifacts.cell_artefacts("walk")["data.h5"] == tmp_path.resolve() / "results/walk/data.h5"


@pytest.mark.parametrize("arguments, message", [
    (["--configfile", "nope.yaml"], "error: nope.yaml: cannot read the config file (No such file or directory)"),
    (["--configfile", str(REPO / "config.yaml"), "--directory", "elsewhere"], "error: --directory elsewhere: no results/ folder here; give the project folder"),
])
def test_stale_names_a_missing_config_or_results_folder_in_one_line(tmp_path, arguments, message):
    result = subprocess.run([sys.executable, "-m", "tdbn", "stale", *arguments], cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert (result.returncode, result.stdout, result.stderr) == (1, "", message + "\n")


def test_stale_finds_an_artefact_of_other_settings_and_what_reads_it(tmp_path, sections):
    """A cell's crbm.h5 stamped with another stage key is stale, and so is its metrics folder;
    an artefact stamped with its own key is not, and a missing one is not stale itself."""
    import h5py

    from tdbn.experiments.cells import stage_keys, stale_artefacts

    walk = {"walk": sections["walk"]}
    keys = stage_keys(sections["walk"])
    cell = tmp_path / "results" / "walk"
    (cell / "metrics").mkdir(parents=True)
    for name, key in (("data.h5", keys["data.h5"]), ("rbm.h5", keys["rbm.h5"]), ("crbm.h5", "another key")):
        with h5py.File(cell / name, "w") as handle:
            handle.attrs["settings_sha256"] = key
    assert stale_artefacts(walk, tmp_path) == {
        cell / "crbm.h5": "built with other settings",
        cell / "metrics": f"reads {cell / 'crbm.h5'}, stale"}
    (cell / "crbm.h5").unlink()
    assert stale_artefacts(walk, tmp_path) == {cell / "metrics": f"reads {cell / 'hidden.h5'}, not built"}


def test_an_rbm_setting_at_its_neutral_value_keeps_the_rbm_key_and_any_other_value_moves_it(sections):
    from tdbn.experiments.cells import stage_keys

    walk = sections["walk"]
    key = stage_keys(walk)["rbm.h5"]
    neutral = {"persistent": False, "sparsity_cost": 0.0, "sparsity_target": 0.3, "balance_clips": False}
    assert stage_keys({**walk, "rbm": {**walk["rbm"], **neutral}})["rbm.h5"] == key
    absent = {key: value for key, value in walk["rbm"].items() if key not in neutral}
    assert stage_keys({**walk, "rbm": absent})["rbm.h5"] == key
    for change in ({"persistent": True}, {"sparsity_cost": 0.1}, {"sparsity_cost": 0.1, "sparsity_target": 0.2},
                   {"balance_clips": True}):
        assert stage_keys({**walk, "rbm": {**walk["rbm"], **change}})["rbm.h5"] != key, change
