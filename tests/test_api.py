"""The Python API (tdbn.load, Experiment, Motion) on the smoke DAG's results: it generates, fills
and exports what the pipeline's stages and commands write, and bad input is one line naming
what to change."""

from __future__ import annotations

import filecmp
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import tdbn
from tdbn import artifacts
from tdbn.artifacts import ArtifactError
from tdbn.experiments.config import ConfigError
from tdbn.experiments.fill import FillError
from tdbn.experiments.scenarios import ScenarioError

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "tests" / "config" / "smoke.yaml"
# A study cell whose settings differ from its base experiment's in a generation setting only:
# it shares the base's trained artefacts and generates with its own control onset.
ONSET_CELL = "studies/onset/step/seed0/three_motions"

pytestmark = pytest.mark.slow


def write_cell(project: Path, cell: str, overrides: dict, owner: str) -> Path:
    """A cell.json as the studies write it (study, variant, seed, experiment, overrides, artefacts
    relative to the project root), its trained artefacts those of ``owner``."""
    study, variant, seed, experiment = cell.split("/")[1:]
    folder = project / "results" / cell
    folder.mkdir(parents=True)
    artefacts = {name: f"results/{owner}/{name}" for name in ("data.h5", "rbm.h5", "hidden.h5", "crbm.h5")}
    (folder / "cell.json").write_text(json.dumps({
        "study": study, "variant": variant, "seed": int(seed.removeprefix("seed")), "experiment": experiment,
        "overrides": overrides, "artefacts": artefacts}))
    return folder


@pytest.fixture(scope="module")
def project(smoke_dag, tmp_path_factory) -> Path:
    """A project folder over the smoke DAG's results: ``config.yaml`` (config.yaml + the smoke overlay, as
    the DAG merged them) and ``results/`` linking each of the DAG's folders, so that nothing is written
    into them; plus a hand-written study cell."""
    from tdbn.experiments.config import load_config_files

    project = tmp_path_factory.mktemp("api_project")
    config = load_config_files([REPO / "config.yaml", SMOKE])
    (project / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    (project / "results").mkdir()
    for entry in (smoke_dag / "results").iterdir():
        (project / "results" / entry.name).symlink_to(entry)
    write_cell(project, ONSET_CELL, {"generate.control_onset_seconds": 0.0}, owner="three_motions")
    return project


@pytest.fixture(scope="module")
def opened(project):
    """Each experiment of the smoke DAG, opened once."""
    cache: dict[str, tdbn.Experiment] = {}

    def open_(name: str) -> tdbn.Experiment:
        if name not in cache:
            cache[name] = tdbn.load(project / "results" / name)
        return cache[name]

    return open_


def generated(project: Path, experiment: str, scenario: str) -> artifacts.Artifact:
    return artifacts.read_artifact(project / "results" / experiment / "generated" / f"{scenario}.h5", "generated")


def test_import_tdbn_leaves_the_api_until_it_is_used():
    code = "import sys, tdbn; before = 'tdbn.api' in sys.modules; tdbn.load; print(before, 'tdbn.api' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.split() == ["False", "True"]


def test_load_gives_data_models_skeleton_and_settings(opened):
    walk_run = opened("walk_run")
    assert walk_run.name == "walk_run" and walk_run.cell is None
    assert walk_run.clips == ["walk", "run"] and walk_run.motions == ["walk", "run"]
    assert walk_run.data["angles"].shape[1] == len(walk_run.channels) == 56
    assert walk_run.rbm.weights_.shape == (56, 150)
    assert walk_run.crbm.order == walk_run.settings["crbm"]["order"]
    assert walk_run.control_units == walk_run.settings["crbm"]["hidden"] == walk_run.crbm.weights_.shape[1]
    assert walk_run.fps == walk_run.settings["fps"] == 40
    assert set(walk_run.skeleton.bones) >= {"lfemur", "rfemur", "head"}
    assert walk_run.settings["crbm"]["epochs"] == 5  # the smoke overlay's, as the artefacts were made


@pytest.mark.parametrize("experiment, scenario", [
    ("walk", "walk_long"),  # no control: the start clip held for `seconds`
    ("walk_root", "walk_long"),  # root: velocity (62 channels)
    ("walk_run", "walk_to_run"),
    ("walk_run", "ramp_up"),
    ("three_motions", "bend_complete"),  # generate.control_onset_seconds = 0.5: the scenarios' onset
    ("three_motions", "bend_interrupted_early"),  # a request cut short by the next one
])
def test_generate_is_the_generate_stage_of_the_same_scenario(project, opened, experiment, scenario):
    """One code path (stages.generate_runs): the datasets of the DAG's file, bit for bit."""
    model = opened(experiment)
    stored = generated(project, experiment, scenario)
    spec = json.loads(stored.attrs["scenario"])
    if "schedule" in spec:
        motion = model.generate(control=spec["schedule"], name=scenario)
    else:
        motion = model.generate(seconds=spec["seconds"], name=scenario)
    assert motion.angles.tobytes() == stored["angles"][0].tobytes()
    assert motion.hidden.tobytes() == stored["hidden"][0].tobytes()
    assert motion.control.tobytes() == stored["control"][0].tobytes()
    assert motion.fps == 40 and motion.mode == stored.attrs["mode"] and motion.name == scenario
    if experiment == "three_motions":  # the onset makes the control move over a second, not step
        assert 0 < motion.control[41].max() < 1


def test_same_seed_same_motion_and_the_stage_seeds_alike(project, opened, tmp_path):
    from tdbn.experiments import stages

    model = opened("walk_run")
    schedule = [{"hold": "walk", "seconds": 1}, {"hold": "run", "seconds": 1}]
    first = model.generate(control=schedule, mode="stochastic", seed=3)
    again = model.generate(control=schedule, mode="stochastic", seed=3)
    other = model.generate(control=schedule, mode="stochastic", seed=4)
    assert first.angles.tobytes() == again.angles.tobytes()
    assert not np.array_equal(first.angles, other.angles)
    assert set(np.unique(first.hidden)) <= {0.0, 1.0}  # stochastic: binary states
    # the generate stage, given that schedule as a scenario named as the API's run, writes the same run
    section = {**model.settings, "seed": 3, "scenarios": {"generate": {"start": "walk", "mode": "stochastic",
                                                                        "schedule": schedule}}}
    paths = model.trained.paths
    out = stages.generate(section, "generate", paths["data"], paths["rbm"], paths["hidden"], paths["crbm"],
                          tmp_path / "generate.h5")
    assert artifacts.read_artifact(out)["angles"][0].tobytes() == first.angles.tobytes()


def test_an_array_control_is_clamped_as_given(opened):
    model = opened("walk_run")
    scheduled = model.generate(control=[{"hold": "walk", "seconds": 1}, {"ramp": "run", "seconds": 1}])
    from_array = model.generate(control=scheduled.control)
    assert from_array.angles.tobytes() == scheduled.angles.tobytes()
    assert from_array.labels[0] == "g = 0.00" and from_array.labels[-1] == "g = 1.00"
    listed = model.generate(control=scheduled.control.tolist(), seconds=2)
    assert listed.angles.tobytes() == scheduled.angles.tobytes()


def test_exports_and_animation_are_the_pipelines(project, opened, tmp_path):
    """to_amc, to_bvh and animate write the DAG's export/ and animations/ files, byte for byte."""
    for experiment, scenario in (("walk", "walk_long"), ("walk_run", "walk_to_run")):
        stored = generated(project, experiment, scenario)
        spec = json.loads(stored.attrs["scenario"])
        model = opened(experiment)
        motion = (model.generate(control=spec["schedule"], name=scenario) if "schedule" in spec
                  else model.generate(seconds=spec["seconds"], name=scenario))
        results = project / "results" / experiment
        assert motion.to_amc(tmp_path / f"{scenario}.amc") == tmp_path / f"{scenario}.amc"
        motion.to_bvh(tmp_path / f"{scenario}.bvh")
        motion.animate(tmp_path / f"{scenario}.gif")
        for name, source in ((f"{scenario}.amc", "export"), (f"{scenario}.asf", "export"),
                             (f"{scenario}.bvh", "export"), (f"{scenario}.gif", "animations")):
            assert filecmp.cmp(tmp_path / name, results / source / name, shallow=False), name


def test_positions_are_the_exported_motion_on_the_ground(opened, tmp_path):
    from tdbn.motion.acclaim import read_amc, read_asf
    from tdbn.motion.kinematics import forward_kinematics
    from tdbn.motion.root import foot_joints

    model = opened("walk")
    motion = model.generate(seconds=2)
    positions = motion.positions()
    assert positions.shape == (80, len(motion.joints), 3) and motion.joints[0] == "root"
    feet = foot_joints(motion.skeleton)
    # the held root puts the lowest foot on the ground (y = 0) in every frame
    np.testing.assert_allclose(positions[:, feet, 1].min(axis=1), 0.0, atol=1e-9)
    amc = motion.to_amc(tmp_path / "walk.amc")
    skeleton = read_asf(tmp_path / "walk.asf")
    names, from_file = forward_kinematics(skeleton, read_amc(amc, skeleton).values)
    assert names == motion.joints
    # the AMC holds the angles exactly (repr), read back through the parser's own path: equal to rounding
    np.testing.assert_allclose(from_file, positions, rtol=0, atol=1e-9)


def test_fill_is_the_fill_command(project, opened, cmu_root):
    """read_amc + fill give the DAG's fill/<part>/<method>.h5 (the `fill` command), bit for bit."""
    model = opened("walk")
    spec = yaml.safe_load((project / "config.yaml").read_text())["experiments"]["walk"]["fill_in"]
    motion = model.read_amc(cmu_root / spec["asf"], cmu_root / spec["amc"])
    for part in spec["parts"]:
        for method in spec["methods"]:
            stored = artifacts.read_artifact(project / "results" / "walk" / "fill" / part / f"{method}.h5", "fill")
            assert motion.angles.tobytes() == stored["observed"].tobytes()
            filled = model.fill(motion, missing=part, from_frame=spec["from_frame"], method=method)
            assert filled.angles.tobytes() == stored["angles"].tobytes(), (part, method)


def test_fill_changes_only_the_missing_channels_from_the_frame_on(opened):
    model = opened("walk")
    walk = model.clip("walk")
    filled = model.fill(walk, missing=["rfemur.rx", "rtibia.rx"])
    columns = [model.channels.index("rfemur.rx"), model.channels.index("rtibia.rx")]
    order = model.crbm.order  # the default first missing frame: the first with a past
    kept = np.ones_like(walk.angles, dtype=bool)
    kept[order:, columns] = False
    assert filled.angles[kept].tobytes() == walk.angles[kept].tobytes()
    assert not np.array_equal(filled.angles[order:, columns], walk.angles[order:, columns])
    assert filled.fps == walk.fps and filled.name == "walk filled"


def test_a_study_cell_opens_with_its_own_settings(project, opened, tmp_path):
    from tdbn.experiments import stages

    cell = tdbn.load(project / "results" / ONSET_CELL)
    assert cell.name == "three_motions" and cell.cell["variant"] == "step"
    assert cell.settings["generate"]["control_onset_seconds"] == 0.0
    assert tdbn.load(project / "results" / ONSET_CELL / "cell.json").settings == cell.settings
    base = opened("three_motions")
    assert cell.trained.paths == base.trained.paths  # the cell.json's artefacts: the base's files
    schedule = json.loads(generated(project, "three_motions", "bend_complete").attrs["scenario"])["schedule"]
    stepped, eased = cell.generate(control=schedule), base.generate(control=schedule)
    assert stepped.control[40].max() == 1.0 and eased.control[40].max() < 1.0  # a step, not the 0.5 s onset
    section = {**cell.settings, "scenarios": {"generate": {"start": "walk", "schedule": schedule}}}
    paths = cell.trained.paths
    out = stages.generate(section, "generate", paths["data"], paths["rbm"], paths["hidden"], paths["crbm"],
                          tmp_path / "generate.h5")
    assert artifacts.read_artifact(out)["angles"][0].tobytes() == stepped.angles.tobytes()


def test_a_cell_without_cell_json_finds_its_artefacts_where_the_dag_builds_them(project):
    # the robustness study's shipped cell at the config's seed is the default DAG's walk: it builds nothing
    folder = project / "results" / "studies" / "robustness" / "shipped" / "seed0" / "walk"
    folder.mkdir(parents=True)
    cell = tdbn.load(folder)
    assert cell.settings["cell"]["study"] == "robustness"
    assert cell.trained.paths == {name: project / "results" / "walk" / f"{name}.h5"
                                  for name in ("data", "hidden", "rbm", "crbm")}


# --------------------------------------------------------------------------- bad input


def one_line(excinfo) -> str:
    message = str(excinfo.value)
    assert "\n" not in message and message
    return message


@pytest.mark.parametrize("call, error, expected", [
    (lambda m: m.generate(control=[{"hold": "jog", "seconds": 1}]), ScenarioError,
     "control[0]: unknown motion 'jog'; experiment walk_run has walk, run"),
    (lambda m: m.generate(control=[{"hold": "walk", "seconds": 1}, {"ramp": "run"}]), ScenarioError,
     "control[1]: give its seconds as a positive number"),
    (lambda m: m.generate(control=[{"hold": "walk", "ramp": "run", "seconds": 1}]), ScenarioError,
     "control[0]: give exactly one of hold, ramp, level"),
    (lambda m: m.generate(control=np.zeros((40, 3))), ScenarioError,
     "control: an array of shape (T, 2) (T frames, one column per control unit of experiment walk_run), not (40, 3)"),
    (lambda m: m.generate(control=np.full((4, 2), np.nan)), ScenarioError, "control: frame 0 is not finite"),
    (lambda m: m.generate(control=[[0.0, 1.0], [0.5]]), ScenarioError, "control: an array (T, 2) of numbers"),
    (lambda m: m.generate(seconds=True), ScenarioError, "seconds=True: give a positive number of seconds"),
    (lambda m: m.generate(control=[{"hold": "walk", "seconds": 1}], seconds=2), ScenarioError,
     "seconds=2: the control schedule lasts 1 s; give seconds=1 or leave it out"),
    (lambda m: m.generate(), ScenarioError, "give seconds="),
    (lambda m: m.generate(seconds=1, mode="gibbs"), ScenarioError, "mode='gibbs': give one of mean_field, stochastic"),
    (lambda m: m.generate(seconds=1, start="bend"), ScenarioError, "start='bend': experiment walk_run has clips"),
    (lambda m: m.fill(m.clip("walk"), missing="tail"), FillError, "missing='tail': unknown part or channel"),
    (lambda m: m.fill(m.clip("walk"), missing="right_leg", from_frame=1), FillError, "from_frame=1: "),
    (lambda m: m.fill(np.zeros((10, 5)), missing="right_leg"), FillError, "motion: an array of shape (T, 56)"),
    (lambda m: m.read_amc("no.asf", "no.amc"), FillError, "asf='no.asf': no such file"),
])
def test_bad_generate_and_fill_input_is_one_line(opened, call, error, expected):
    with pytest.raises(error) as excinfo:
        call(opened("walk_run"))
    assert expected in one_line(excinfo)


def test_a_schedule_for_an_experiment_without_control_is_one_line(opened):
    with pytest.raises(ScenarioError) as excinfo:
        opened("walk").generate(control=[{"hold": "walk", "seconds": 1}])
    assert one_line(excinfo) == "control: experiment walk has no control; give seconds= alone"


def test_bad_folders_are_one_line(project, tmp_path):
    (tmp_path / "empty").mkdir()
    cases = [
        (tmp_path / "empty", ArtifactError, "not a trained experiment (no crbm.h5 or cell.json in it)"),
        (tmp_path / "absent", ArtifactError, "no such folder"),
        (project / "results" / "benchmarks", ArtifactError, "not a trained experiment"),
    ]
    for folder, error, expected in cases:
        with pytest.raises(error) as excinfo:
            tdbn.load(folder)
        assert expected in one_line(excinfo)
    # the repository's config.yaml without the smoke overlay: other epochs than the files were made with
    with pytest.raises(ConfigError) as excinfo:
        tdbn.load(project / "results" / "walk", config=REPO / "config.yaml")
    assert "(its settings_sha256 differs); give load(" in one_line(excinfo)
    broken = project / "results" / "studies" / "onset" / "broken" / "seed0" / "three_motions"
    broken.mkdir(parents=True)
    (broken / "cell.json").write_text("{not json")
    with pytest.raises(ArtifactError) as excinfo:
        tdbn.load(broken)
    assert "not a readable cell.json" in one_line(excinfo)


def test_a_folder_outside_a_project_needs_its_config(project, tmp_path):
    copy = tmp_path / "walk"
    os.symlink(os.path.realpath(project / "results" / "walk"), copy)
    with pytest.raises(ConfigError) as excinfo:
        tdbn.load(copy)
    assert "no config.yaml above it; give load(" in one_line(excinfo)
    model = tdbn.load(copy, config=[REPO / "config.yaml", SMOKE])
    # its cell.json names the artefacts where the pipeline wrote them: the files the link shows
    assert model.name == "walk" and model.trained.paths["crbm"].resolve() == (copy / "crbm.h5").resolve()


# --------------------------------------------------------------------------- docs/api.md


def python_blocks(markdown: str) -> list[str]:
    """The ```python blocks of a Markdown text, in order."""
    blocks, block = [], None
    for line in markdown.splitlines():
        if block is None and line.strip() == "```python":
            block = []
        elif block is not None and line.strip() == "```":
            blocks.append("\n".join(block))
            block = None
        elif block is not None:
            block.append(line)
    assert block is None, "an unclosed ```python block"
    return blocks


def test_the_examples_of_docs_api_md_run(project, cmu_root, monkeypatch, capsys):
    """Every example of docs/api.md, in order and in one namespace, in a project whose results are
    the smoke DAG's (and whose data/cmu is the CMU root)."""
    blocks = python_blocks((REPO / "docs" / "api.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 6
    (project / "data").mkdir(exist_ok=True)
    if not (project / "data" / "cmu").exists():
        (project / "data" / "cmu").symlink_to(cmu_root)
    monkeypatch.chdir(project)
    namespace: dict = {}
    for number, block in enumerate(blocks):
        exec(compile(block, f"docs/api.md, python block {number + 1}", "exec"), namespace)
    printed = capsys.readouterr().out
    assert "control[0]: unknown motion 'jog'; experiment walk_run has walk, run" in printed
    assert "<tdbn.Experiment walk_run" in printed
    for name in ("walk_to_run.amc", "walk_to_run.asf", "walk_to_run.bvh", "walk_to_run.gif"):
        assert (project / name).stat().st_size > 0
