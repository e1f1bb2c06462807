"""Root placement (tdbn.motion.root) on the real CMU clips: ground contact, the root's own motion."""

from __future__ import annotations

import numpy as np
import pytest

from tdbn.motion.acclaim import read_amc
from tdbn.motion.root import root_pose
from tdbn.motion.root import (
    ROOT_CHANNELS,
    ground_contact,
    integrate_root,
    lowest_foot_heights,
    path_length,
    place_frames,
    place_root,
    root_velocity,
)


def _clip(cmu_root, skeleton, name, start=0, stop=None):
    motion = read_amc(cmu_root / "subjects" / "02" / f"{name}.amc", skeleton)
    channels = skeleton.channels()
    return channels, motion.angles(channels)[start:stop:3], motion.root[start:stop:3]


def test_ground_contact_puts_the_lowest_foot_on_the_ground_in_the_bend(cmu_root, skeleton):
    channels, angles, root = _clip(cmu_root, skeleton, "02_06", 60, 246)
    pose = root_pose(skeleton, root)
    track = ground_contact(skeleton, channels, angles, pose)
    heights = lowest_foot_heights(skeleton, channels, angles, track)
    np.testing.assert_allclose(heights, 0.0, atol=1e-9)
    # the pelvis drops in the bend (about 6.5 units in the training clip) and so does the placed root
    assert np.ptp(track[:, 1]) > 5.0
    np.testing.assert_array_equal(track[:, [0, 2, 4]], 0.0)
    assert track[0, 3] == pytest.approx(pose.rotation[0])
    # a held root at the mean height instead lifts the feet off the ground by as much
    held = lowest_foot_heights(skeleton, channels, angles, np.tile([0, pose.height, 0, *pose.rotation], (len(angles), 1)))
    assert np.ptp(held) > 5.0


@pytest.mark.parametrize("name", ["02_01", "02_03"])
def test_root_velocity_and_integration_are_inverse(cmu_root, skeleton, name):
    channels, angles, root = _clip(cmu_root, skeleton, name)
    velocity = root_velocity(skeleton, root)
    assert velocity.shape == (len(root), len(ROOT_CHANNELS))
    track = integrate_root(skeleton, velocity)
    np.testing.assert_allclose(root_velocity(skeleton, track), velocity, atol=1e-9)
    np.testing.assert_array_equal(track[0, [0, 2]], 0.0)
    assert path_length(skeleton, track) == pytest.approx(path_length(skeleton, root))
    # the same motion, moved and turned: the feet stay as high
    np.testing.assert_allclose(lowest_foot_heights(skeleton, channels, angles, track),
                               lowest_foot_heights(skeleton, channels, angles, root), atol=1e-9)


def test_walk_travels_forward_and_a_run_faster(cmu_root, skeleton):
    walk = root_velocity(skeleton, _clip(cmu_root, skeleton, "02_01")[2])
    run = root_velocity(skeleton, _clip(cmu_root, skeleton, "02_03")[2])
    forward = ROOT_CHANNELS.index("root.forward")
    assert 0.4 < walk[:, forward].mean() < 0.7  # about 21 units/s at 40 fps
    assert run[:, forward].mean() > 1.8 * walk[:, forward].mean()


def test_integration_of_a_straight_constant_step(skeleton):
    steps = np.zeros((11, len(ROOT_CHANNELS)))
    steps[:, ROOT_CHANNELS.index("root.forward")] = 0.5
    steps[:, ROOT_CHANNELS.index("root.height")] = 17.0
    track = integrate_root(skeleton, steps)
    np.testing.assert_allclose(track[:, 2], 0.5 * np.arange(11))
    np.testing.assert_allclose(track[:, [0, 3, 4, 5]], 0.0, atol=1e-12)
    np.testing.assert_array_equal(track[:, 1], 17.0)
    # a quarter turn over the run: the path bends towards +x (the left of a figure facing +z)
    steps[:, ROOT_CHANNELS.index("root.turn")] = 9.0
    turned = integrate_root(skeleton, steps)
    assert turned[-1, 4] == pytest.approx(90.0)
    assert turned[-1, 0] > 1.0
    assert path_length(skeleton, turned) == pytest.approx(5.0)


def test_place_root_integrates_root_channels_and_grounds_the_rest(cmu_root, skeleton):
    channels, angles, root = _clip(cmu_root, skeleton, "02_01")
    velocity = root_velocity(skeleton, root)
    joint_channels, joint_angles, track = place_root(skeleton, [*channels, *ROOT_CHANNELS],
                                                     np.hstack([angles, velocity]))
    assert joint_channels == channels
    np.testing.assert_array_equal(joint_angles, angles)
    np.testing.assert_allclose(track, integrate_root(skeleton, velocity))
    _, _, grounded = place_root(skeleton, channels, angles)
    np.testing.assert_allclose(lowest_foot_heights(skeleton, channels, angles, grounded), 0.0, atol=1e-9)
    # each frame on its own: no travel, the learned height kept
    _, _, still = place_frames(skeleton, [*channels, *ROOT_CHANNELS], np.hstack([angles, velocity]))
    np.testing.assert_allclose(still[:, [0, 2]], 0.0, atol=1e-12)
    np.testing.assert_allclose(still[:, 1], root[:, 1])
    with pytest.raises(ValueError, match="root channels"):
        place_root(skeleton, [*channels, "root.forward"], np.hstack([angles, velocity[:, :1]]))


# --- root: velocity through the data layer, the metrics and the export --------------------------


@pytest.fixture(scope="module")
def walk_root_data(cmu_root):
    from pathlib import Path

    from tdbn.experiments.config import experiment_section, load_config
    from tdbn.motion import dataset

    config = load_config(Path(__file__).resolve().parents[1] / "config.yaml")
    section = experiment_section(config, "walk_root")
    assert section["root"] == "velocity"
    return section, dataset.build_dataset(cmu_root, section["clips"], section["control"], 20, 40,
                                          root_motion=section["root"])


def test_the_root_part_preset_gives_the_root_channels_a_part_and_its_own_hidden_units(walk_root_data, cmu_root):
    from tdbn.experiments.config import hidden_units_of_parts, parts_with_channels
    from tdbn.models.training import block_mask
    from tdbn.motion import dataset

    section, data = walk_root_data
    split = dataset.build_dataset(cmu_root, section["clips"], section["control"], 20, 40, root_motion="velocity",
                                  parts="cmu_asf_root")
    root = dataset.PARTS.index("root")
    assert split.part[-len(ROOT_CHANNELS):].tolist() == [root] * len(ROOT_CHANNELS)
    assert np.array_equal(split.part[:-len(ROOT_CHANNELS)], data.part[:-len(ROOT_CHANNELS)])
    assert parts_with_channels(section) == set(dataset.PARTS) - {"root"}
    six = parts_with_channels({**section, "parts": "cmu_asf_root"})
    assert six == set(dataset.PARTS) and parts_with_channels({**section, "parts": "cmu_asf_root", "root": "none"}) \
        == set(dataset.PARTS) - {"root"}
    counts = hidden_units_of_parts({**section["rbm"], "hidden_of_part": {"root": 10}}, six)
    assert counts == [30, 30, 30, 30, 30, 10]
    mask = block_mask(split.part, counts, n_parts=len(dataset.PARTS))
    assert mask.shape == (len(split.channels), 160)
    assert mask[-len(ROOT_CHANNELS):, 150:].all() and not mask[-len(ROOT_CHANNELS):, :150].any()
    assert not mask[:-len(ROOT_CHANNELS), 150:].any()


def test_root_velocity_adds_six_trunk_channels_and_none_adds_none(walk_root_data, cmu_root, skeleton):
    from tdbn.motion import dataset

    section, data = walk_root_data
    assert data.channels[-len(ROOT_CHANNELS):] == list(ROOT_CHANNELS)
    assert data.angles.shape == (115, 56 + len(ROOT_CHANNELS))
    assert data.part[-len(ROOT_CHANNELS):].tolist() == [dataset.PARTS.index("trunk")] * len(ROOT_CHANNELS)
    _, _, root = _clip(cmu_root, skeleton, "02_01")
    np.testing.assert_array_equal(data.angles[:, 56:], root_velocity(skeleton, root))
    plain = dataset.build_dataset(cmu_root, section["clips"], section["control"], 20, 40)
    assert len(plain.channels) == 56
    np.testing.assert_array_equal(plain.angles, data.angles[:, :56])


def _experiment(data, generated_angles, skeleton):
    from tdbn.artifacts import Artifact
    from tdbn.measures.metrics import Experiment

    datasets = {**data.datasets(), "channels": np.array(data.channels), "clip_names": np.array(data.clip_names)}
    generated = {"walk_long": Artifact(path="walk_long.h5", datasets={"angles": generated_angles[None]},
                                       attrs={"scenario": "{}"})}
    return Experiment(Artifact(path="data.h5", datasets=datasets, attrs={"fps": 40.0}), generated, skeleton)


def test_root_metrics_compare_the_pace_with_the_training_walk(walk_root_data, skeleton):
    from tdbn.measures.metrics import root_metrics

    _, data = walk_root_data
    rows = root_metrics(_experiment(data, data.angles, skeleton))["summary"].set_index("metric")
    assert rows.loc["root_pace_ratio", "value"] == pytest.approx(1.0)
    assert rows.loc["root_pace_training", "value"] == pytest.approx(20.9, abs=0.1)  # ASF units per second
    assert bool(rows.loc["root_pace_ratio", "ok"])
    assert not any(metric.startswith("foot_") for metric in rows.index)  # the feet: the fidelity group
    # the same legs on a treadmill: no pace
    treadmill = data.angles.copy()
    treadmill[:, [data.channels.index(c) for c in ("root.forward", "root.lateral", "root.turn")]] = 0.0
    rows = root_metrics(_experiment(data, treadmill, skeleton))["summary"].set_index("metric")
    assert rows.loc["root_pace_ratio", "value"] == pytest.approx(0.0)
    assert not bool(rows.loc["root_pace_ratio", "ok"])


def test_export_of_a_root_velocity_walk_travels(walk_root_data, skeleton, subject2_asf, tmp_path):
    from tdbn.artifacts import write_artifact
    from tdbn.cli import main

    _, data = walk_root_data
    data_path = write_artifact(tmp_path / "data.h5", "data", data.datasets(), section={},
                               attrs={"fps": 40.0, "source_fps": 120.0})
    runs = np.stack([data.angles[:40], data.angles[40:80]])
    generated = write_artifact(
        tmp_path / "walk_long.h5", "generated",
        {"hidden": np.zeros((2, 40, 150)), "angles": runs, "control": np.zeros((2, 40, 0))},
        section={}, attrs={"scenario": {"name": "walk_long"}, "seed": 0, "mode": "mean_field"})
    amc = tmp_path / "export" / "walk_long.amc"
    assert main(["export", "--generated", str(generated), "--data", str(data_path), "--asf", str(subject2_asf),
                 "--amc", str(amc), "--run", "1", "--root-height", "0"]) == 0
    back = read_amc(amc, skeleton)
    np.testing.assert_allclose(back.root, integrate_root(skeleton, data.angles[40:80, 56:]), atol=1e-9)
    assert back.root[-1, 2] > 15.0  # about 0.5 units a frame along +z
    assert main(["animate", "--generated", str(generated), "--data", str(data_path), "--asf", str(subject2_asf),
                 "-o", str(tmp_path / "walk.gif"), "--root-height", "0"]) == 0
