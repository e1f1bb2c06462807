"""The data layer on the real CMU files: config, data source, dataset, artefacts."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tdbn import artifacts
from tdbn.motion import cmu, dataset
from tdbn.experiments import stages
from tdbn.motion.acclaim import read_asf
from tdbn.cli import main
from tdbn.experiments.config import ConfigError, experiment_section, load_config, schema_defaults, validate_config

REPO = Path(__file__).resolve().parents[1]
@pytest.fixture(scope="module")
def sums(cmu_root) -> dict[str, str]:
    """The CMU copy's own SHA256SUMS: relative path -> SHA-256."""
    lines = (cmu_root / "SHA256SUMS").read_text().splitlines()
    return {line.split()[1]: line.split()[0] for line in lines if line.strip()}


@pytest.fixture(scope="module")
def config() -> dict:
    return load_config(REPO / "config.yaml")


def raw_amc_rows(path: Path) -> dict[str, list[list[float]]]:
    """An independent reading of an AMC file: bone -> its values in every frame."""
    rows: dict[str, list[list[float]]] = {}
    for line in path.read_text().splitlines():
        tokens = line.split()
        if not tokens or tokens[0].startswith(("#", ":")) or tokens[0].isdigit():
            continue
        rows.setdefault(tokens[0], []).append([float(t) for t in tokens[1:]])
    return rows


# --- config -------------------------------------------------------------------------

def test_shipped_config_is_valid(config):
    assert set(config["experiments"]) == {"walk", "walk_root", "walk_run", "three_motions"}


def test_schema_rejects_unknown_key_naming_it(config):
    bad = copy.deepcopy(config)
    bad["experiments"]["walk"]["rbm"] = {"learnin_rate": 0.1}
    with pytest.raises(ConfigError, match=r"experiments\.walk\.rbm.*learnin_rate"):
        validate_config(bad)


def test_schema_rejects_wrong_type_naming_the_key(config):
    bad = copy.deepcopy(config)
    bad["experiments"]["walk_run"]["clips"][0]["start"] = "zero"
    with pytest.raises(ConfigError, match=r"experiments\.walk_run\.clips\.0\.start"):
        validate_config(bad)


def test_pinned_checksums_match_the_shared_sums(config, sums):
    for name in config["experiments"]:
        for relative, digest in cmu.pinned_checksums(config["experiments"][name]["clips"]).items():
            assert sums[relative] == digest


def test_section_overlays_defaults_and_hashes_stably(config):
    section = experiment_section(config, "three_motions")
    own = config["experiments"]["three_motions"]["crbm"]
    assert section["crbm"]["hidden"] == own["hidden"] and section["crbm"]["order"] == own["order"]
    # keys the experiment does not set come from the defaults
    assert section["crbm"]["momentum"] == config["defaults"]["crbm"]["momentum"]
    # and what neither sets from the schema's default:, under the config's own and the experiment's
    schema = schema_defaults("rbm")
    assert schema["mask"] == "block" and schema["visible_std"] == 1.0 and schema["balance_clips"] is False
    assert section["rbm"] == {**schema, **config["defaults"]["rbm"], **config["experiments"]["three_motions"]["rbm"]}
    assert section["rbm"]["cd_k"] == 5 != config["defaults"]["rbm"]["cd_k"]
    assert section["crbm"]["precision"] == config["defaults"]["crbm"]["precision"] == "float32"  # not float64
    assert (section["model"], section["root"], section["crbm"]["history_noise"]) == ("tdbn", "none", 0.0)
    assert section["scenarios"]["bend_hold"]["runs"] == 1
    from tdbn.hashing import config_sha256

    assert config_sha256(section) == config_sha256(experiment_section(config, "three_motions"))
    other = experiment_section({**config, "seed": 7}, "three_motions")
    assert config_sha256(other) != config_sha256(section)


# --- where the data comes from ---------------------------------------------------------

def test_root_precedence(monkeypatch):
    monkeypatch.delenv(cmu.ENV_ROOT, raising=False)
    assert cmu.resolve_root("data/cmu") == Path("data/cmu")
    monkeypatch.setenv(cmu.ENV_ROOT, "/env/root")
    assert cmu.resolve_root("data/cmu") == Path("/env/root")
    assert cmu.resolve_root("data/cmu", "/cli/root") == Path("/cli/root")


def test_missing_file_offline_names_file_url_and_place(tmp_path):
    url = "http://127.0.0.1:9/subjects/02/02_01.amc"  # nothing listens on the discard port
    with pytest.raises(cmu.DataSourceError) as info:
        cmu.fetch(tmp_path / "subjects" / "02" / "02_01.amc", url, "0" * 64, timeout=2)
    message = str(info.value)
    assert "02_01.amc" in message and url in message and "put it at" in message
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]


def test_require_names_the_url(tmp_path):
    with pytest.raises(cmu.DataSourceError, match=r"http://mocap\.cs\.cmu\.edu/subjects/02/02_01\.amc"):
        cmu.require(tmp_path, "subjects/02/02_01.amc", None)


def test_checksum_mismatch_names_file_and_both_sums(tmp_path, walk_amc, sums):
    target = tmp_path / "02_01.amc"
    shutil.copy(walk_amc, target)
    with target.open("a") as handle:
        handle.write("\n")
    with pytest.raises(cmu.DataSourceError) as info:
        cmu.verify(target, sums["subjects/02/02_01.amc"])
    message = str(info.value)
    assert str(target) in message and sums["subjects/02/02_01.amc"] in message
    assert artifacts.sha256_file(target) in message


def test_fetch_accepts_a_present_file_with_the_right_sum(cmu_root, sums):
    path = cmu_root / "subjects" / "02" / "02_03.amc"
    assert cmu.fetch(path, "http://unused.invalid/", sums["subjects/02/02_03.amc"]) == path


# --- the dataset -----------------------------------------------------------------------

def test_walk_angles_are_every_third_frame_of_the_amc(config, cmu_root, tmp_path):
    section = experiment_section(config, "walk")
    out = stages.preprocess(section, cmu_root, tmp_path / "walk" / "data.h5")
    data = artifacts.read_artifact(out, "data")
    rows = raw_amc_rows(cmu_root / "subjects" / "02" / "02_01.amc")
    skeleton = read_asf(cmu_root / "subjects" / "02" / "02.asf")
    assert data["angles"].shape == (len(range(0, 343, 3)), 56)
    for column, channel in enumerate(data["channels"]):
        bone, dof = channel.split(".")
        dofs = list(skeleton.bones[bone].dof)
        np.testing.assert_array_equal(data["angles"][:, column], np.array(rows[bone])[::3, dofs.index(dof)])
    assert data.attrs["fps"] == 40.0 and data.attrs["source_fps"] == 120.0


def test_channels_parts_and_normalisation(config, cmu_root):
    section = experiment_section(config, "walk_run")
    units = section["crbm"]["hidden"]
    data = dataset.build_dataset(cmu_root, section["clips"], section["control"], units, 40)
    assert len(data.channels) == 56 and data.channels[0] == "lfemur.rx"
    assert np.bincount(data.part).tolist() == [7, 7, 12, 12, 18]
    assert data.clip_names == ["walk", "run"]
    assert np.bincount(data.clip_index).tolist() == [115, 58]
    constant = data.angles.std(axis=0) < 1e-8
    assert constant.sum() == 6
    np.testing.assert_array_equal(data.std[constant], 1.0)
    np.testing.assert_allclose(data.normalized[:, constant], 0.0, atol=1e-12)
    np.testing.assert_allclose(data.normalized[:, ~constant].mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(data.normalized[:, ~constant].std(axis=0), 1.0, atol=1e-12)
    # gait control: every unit holds the clip's level
    assert data.control.shape == (173, units)
    np.testing.assert_array_equal(data.control[data.clip_index == 0], 0.0)
    np.testing.assert_array_equal(data.control[data.clip_index == 1], 1.0)


def test_one_hot_blocks(config, cmu_root):
    section = experiment_section(config, "three_motions")
    data = dataset.build_dataset(cmu_root, section["clips"], section["control"], 21, 40)
    assert data.clip_names == ["walk", "bend", "run"]
    for clip in range(3):
        rows = data.control[data.clip_index == clip]
        expected = np.zeros(21)
        expected[clip * 7 : (clip + 1) * 7] = 1
        np.testing.assert_array_equal(rows, np.tile(expected, (len(rows), 1)))
    # the bend crop: frames 60..245 at 120 fps, every 3rd
    assert (data.clip_index == 1).sum() == len(range(60, 246, 3))
    with pytest.raises(dataset.DatasetError, match="equal blocks"):
        dataset.control_vector(section["control"], 20, "walk")


def test_walk_has_no_control(config, cmu_root):
    section = experiment_section(config, "walk")
    data = dataset.build_dataset(cmu_root, section["clips"], section["control"], 20, 40)
    assert data.control.shape == (115, 0)


def test_crop_past_the_end_is_a_clear_error(config, cmu_root):
    clips = copy.deepcopy(experiment_section(config, "walk")["clips"])
    clips[0]["stop"] = 10_000
    with pytest.raises(dataset.DatasetError, match=r"02_01\.amc.*10000.*343 frames"):
        dataset.build_dataset(cmu_root, clips, {"scheme": "none"}, 0, 40)


# --- artefacts ---------------------------------------------------------------------------

def test_artifact_has_provenance_and_inputs(config, cmu_root, tmp_path):
    section = experiment_section(config, "walk")
    out = stages.preprocess(section, cmu_root, tmp_path / "data.h5")
    data = artifacts.read_artifact(out, "data")
    assert artifacts.contract_problems(data, "data") == []
    inputs = data.inputs
    assert {Path(p).name for p in inputs} == {"02.asf", "02_01.amc"}
    for path, digest in inputs.items():
        assert artifacts.sha256_file(path) == digest
    from tdbn.hashing import config_sha256

    assert data.attrs["config_sha256"] == config_sha256(section)
    assert data.attrs["schema_version"] == artifacts.SCHEMA_VERSION


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "x.h5"

    class Boom:
        def __array__(self, *args, **kwargs):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        artifacts.write_artifact(target, "hidden", {"hidden": np.zeros((2, 2)), "bad": Boom()}, section={})
    assert list(tmp_path.iterdir()) == []


def test_contract_problems_are_reported(tmp_path):
    target = artifacts.write_artifact(tmp_path / "h.h5", "hidden", {"hidden": np.zeros(3)}, section={})
    with pytest.raises(artifacts.ArtifactError, match="dimensions"):
        artifacts.read_artifact(target, "hidden")
    with pytest.raises(artifacts.ArtifactError, match="stage"):
        artifacts.read_artifact(target, "rbm")


def test_inspect_prints_provenance_first(config, cmu_root, tmp_path, capsys):
    out = stages.preprocess(experiment_section(config, "walk"), cmu_root, tmp_path / "data.h5")
    assert main(["inspect", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.index("provenance:") < text.index("datasets:")
    assert "config_sha256" in text and "angles  shape=(115, 56)  dtype=float64" in text
    assert "channels  shape=(56,)  dtype=utf-8 string" in text


def test_preprocess_command_reports_missing_data(config, tmp_path, capsys):
    section = json.dumps(experiment_section(config, "walk"))
    code = main(["preprocess", "--section", section, "--root", str(tmp_path), "--output", str(tmp_path / "d.h5")])
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "02.asf" in err and "Traceback" not in err
    assert not (tmp_path / "d.h5").exists()
