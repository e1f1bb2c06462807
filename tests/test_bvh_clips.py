"""Experiments that learn from BVH clips: config checks, the preprocess stage, fill, the exports.

The clip is the suite's BVH export of CMU 02_01 at 120 fps (tests of a file Blender wrote:
tests/test_blender_bvh.py); the model is trained with the walk's settings, fewer epochs.
A bad BVH file stops training, ``fill`` and ``validate`` with one line naming the file and
line, and nothing is written.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdbn import artifacts
from tdbn.experiments import stages
from tdbn.experiments.config import ConfigError, check_section, experiment_section, load_config
from tdbn.motion.bvh import hold_still, read_bvh
from tdbn.motion.dataset import build_dataset
from tdbn.motion.export import export_bvh
from tdbn.motion.root import root_pose
from tdbn.motion.parts import PRESETS

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def clip_file(tmp_path_factory, skeleton, walk) -> Path:
    return export_bvh(tmp_path_factory.mktemp("clip") / "02_01.bvh", skeleton, walk, frame_time=1 / 120)


def bvh_section(path: Path, **changes) -> dict:
    section = experiment_section(load_config(REPO / "config.yaml"), "walk")
    section["experiment"] = "walk_bvh"
    section["clips"] = [{"name": "walk", "bvh": str(path), "start": 0, "stop": None,
                         "sha256": artifacts.sha256_file(path)}]
    section.update(changes)
    return section


@pytest.fixture(scope="module")
def bvh_model(tmp_path_factory, clip_file, cmu_root) -> Path:
    """results/walk_bvh trained from the clip (the walk's settings, 60 RBM and 10 CRBM epochs)."""
    section = bvh_section(clip_file)
    section["rbm"] = {**section["rbm"], "epochs": 60}
    section["crbm"] = {**section["crbm"], "epochs": 10}
    section["scenarios"] = {"walk_long": {"seconds": 3}}
    folder = tmp_path_factory.mktemp("results") / "walk_bvh"
    stages.preprocess(section, cmu_root, folder / "data.h5")
    stages.train_rbm(section, folder / "data.h5", folder / "rbm.h5")
    stages.encode(section, folder / "data.h5", folder / "rbm.h5", folder / "hidden.h5")
    stages.train_crbm(section, folder / "data.h5", folder / "hidden.h5", folder / "crbm.h5")
    stages.generate(section, "walk_long", folder / "data.h5", folder / "rbm.h5", folder / "hidden.h5",
                    folder / "crbm.h5", folder / "generated" / "walk_long.h5")
    return folder


def test_data_are_the_files_rotation_channels_at_the_model_rate(bvh_model, clip_file, cmu_root):
    data = artifacts.read_artifact(bvh_model / "data.h5", "data")
    motion = read_bvh(clip_file)
    channels = [str(c) for c in data["channels"]]
    assert channels == motion.channels() and len(channels) == 90
    assert np.array_equal(data["angles"], hold_still(motion.angles())[::3])
    assert (data.attrs["fps"], data.attrs["source_fps"]) == (40.0, 120.0)
    # the parts of the ASF names: a BVH joint's channels are in its ASF bone's part
    walk = build_dataset(cmu_root, experiment_section(load_config(REPO / "config.yaml"), "walk")["clips"],
                         {"scheme": "none"}, 0, 40)
    asf_part = {c.split(".")[0]: p for c, p in zip(walk.channels, walk.part)}
    assert all(p == asf_part[c.split(".")[0]] for c, p in zip(channels, data["part"]) if c.split(".")[0] in asf_part)
    # the skeleton beside it is the file's hierarchy; the held root is the ASF clip's to rounding
    skeleton = read_bvh(bvh_model / "skeleton.bvh")
    assert [(j.name, j.parent, j.channels) for j in skeleton.joints.values()] == \
        [(j.name, j.parent, j.channels) for j in motion.joints.values()]
    assert all(np.array_equal(skeleton.joints[n].offset, j.offset) for n, j in motion.joints.items())
    pose = json.loads(data.attrs["root_pose"])
    asf_pose = root_pose(walk.skeleton, walk.roots)
    assert abs(pose["height"] - asf_pose.height) < 1e-7
    assert np.allclose(pose["rotation"], asf_pose.rotation, atol=1e-6)  # Euler angles written with 8 decimals


def test_export_writes_bvh_of_the_same_hierarchy_and_no_amc(bvh_model, tmp_path):
    out = tmp_path / "walk_long.bvh"
    command = [sys.executable, "-m", "tdbn", "export", "--generated", str(bvh_model / "generated" / "walk_long.h5"),
               "--data", str(bvh_model / "data.h5")]
    result = subprocess.run([*command, "--bvh", str(out)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    written, skeleton = read_bvh(out), read_bvh(bvh_model / "skeleton.bvh")
    assert [(j.name, j.channels) for j in written.joints.values()] == \
        [(j.name, j.channels) for j in skeleton.joints.values()]
    generated = artifacts.read_artifact(bvh_model / "generated" / "walk_long.h5", "generated")
    assert written.n_frames == generated["angles"].shape[1] and written.fps == 40.0
    assert np.abs(written.angles() - generated["angles"][0]).max() <= 5e-9  # 8 decimals
    amc = subprocess.run([*command, "--amc", str(tmp_path / "walk_long.amc")], capture_output=True, text=True)
    assert amc.returncode == 2 and "exports BVH only" in amc.stderr
    assert not (tmp_path / "walk_long.amc").exists()


def test_fill_reads_a_bvh_motion(bvh_model, clip_file, tmp_path):
    out = tmp_path / "filled.h5"
    result = subprocess.run([sys.executable, "-m", "tdbn", "fill", "--model", str(bvh_model), "--bvh",
                             str(clip_file), "--missing", "right_leg", "--from-frame", "40", "-o", str(out),
                             "--bvh-out", str(tmp_path / "filled.bvh")], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    filled = artifacts.read_artifact(out, "fill")
    missing = filled["missing"]
    assert {str(c).split(".")[0] for c in np.array(filled["channels"])[missing]} == {"rfemur", "rtibia", "rfoot",
                                                                                    "rtoes"}
    assert np.array_equal(filled["angles"][:, ~missing], filled["observed"][:, ~missing])
    assert list(read_bvh(tmp_path / "filled.bvh").joints) == list(read_bvh(clip_file).joints)


CORRUPTIONS = {  # kind -> (the line to change: a predicate on its text, how)
    "hierarchy": (lambda line: line.strip().startswith("OFFSET"), lambda line: line.rsplit(" ", 1)[0]),
    "channel_count": (lambda line: line[:1].isdigit() or line[:1] == "-", lambda line: line + " 0.5"),
    "frame_time": (lambda line: line.startswith("Frame Time:"), lambda line: "Frame Time: 0"),
    "nan": (lambda line: line[:1].isdigit() or line[:1] == "-", lambda line: "nan " + line.split(" ", 1)[1]),
}


def corrupted(clip_file: Path, folder: Path, kind: str) -> tuple[Path, int]:
    lines = clip_file.read_text().split("\n")
    which, how = CORRUPTIONS[kind]
    index = next(k for k, line in enumerate(lines) if k > 2 and which(line))
    lines[index] = how(lines[index])
    path = folder / f"{kind}.bvh"
    path.write_text("\n".join(lines))
    return path, index + 1


@pytest.mark.parametrize("kind", CORRUPTIONS)
def test_bad_bvh_is_one_line_and_nothing_is_written(kind, clip_file, bvh_model, tmp_path, cmu_root):
    path, line = corrupted(clip_file, tmp_path, kind)
    where = f"{path}:{line}: expected"
    out = tmp_path / "out"
    section = bvh_section(path)
    runs = {
        "preprocess": ["preprocess", "--section", json.dumps(section), "--root", str(cmu_root),
                       "--output", str(out / "data.h5")],
        "fill": ["fill", "--model", str(bvh_model), "--bvh", str(path), "--missing", "right_leg",
                 "-o", str(out / "filled.h5")],
        "validate": ["validate", str(path)],
    }
    for command, args in runs.items():
        result = subprocess.run([sys.executable, "-m", "tdbn", *args], capture_output=True, text=True)
        assert result.returncode == 1, (command, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and where in lines[0], (command, result.stderr)
        assert not out.exists() or not list(out.iterdir()), (command, list(out.iterdir()))
    # and the DAG stops at its start on it, naming the clip's key
    with pytest.raises(ConfigError, match=rf"clips\[0\]\.bvh = .*{path}:{line}: expected"):
        check_section(section)


def test_a_joint_in_no_part_is_named(clip_file, cmu_root, tmp_path):
    section = bvh_section(clip_file, parts="cmu_bvh")
    with pytest.raises(ConfigError, match=r"joint 'lhipjoint' is in no body part of parts: cmu_bvh; add it"):
        stages.preprocess(section, cmu_root, tmp_path / "data.h5")
    assert not list(tmp_path.iterdir())
    custom = {part: list(joints) for part, joints in PRESETS["cmu_asf"].items()}
    custom["trunk"].remove("head")
    with pytest.raises(ConfigError, match=r"joint 'head' is in no body part of parts: the experiment's mapping"):
        stages.preprocess(bvh_section(clip_file, parts=custom), cmu_root, tmp_path / "data.h5")


def test_a_rate_the_model_fps_does_not_divide_is_one_error(clip_file, tmp_path):
    path = tmp_path / "at30.bvh"
    path.write_text(clip_file.read_text().replace("Frame Time: 0.008333333333", "Frame Time: 0.0333333"))
    assert read_bvh(path).fps == 30.0
    with pytest.raises(ConfigError, match=r"clips\[0\]\.bvh = .*its frame time makes 30 fps, which fps = 40 does "
                                          r"not divide"):
        check_section(bvh_section(path))
    check_section(bvh_section(path, fps=30.0))  # at its own rate, every frame


def test_the_default_target_with_the_bvh_overlay_asks_only_bvh_exports_of_walk_bvh(tmp_path, cmu_root):
    """`snakemake --configfile config.yaml overlays/bvh.yaml` (and `docs` over it) plans the
    BVH exports of walk_bvh, which has no AMC to write."""
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "all", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path),
         "--cores", "1", "--configfile", str(REPO / "config.yaml"), str(REPO / "overlays" / "bvh.yaml")],
        env={**os.environ, "TDBN_CMU_ROOT": str(cmu_root)}, capture_output=True, text=True,
        timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    planned = result.stdout + result.stderr
    assert "results/walk_bvh/export/walk_long.bvh" in planned
    assert "results/walk_bvh/export/walk_long.amc" not in planned
    assert "results/walk/export/walk_long.amc" in planned
