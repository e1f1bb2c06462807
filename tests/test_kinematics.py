"""Tests of tdbn.motion.kinematics against hand-worked poses and an independent reference.

The reference below follows the Acclaim specification literally: row vectors
(``v' = v M``), 4x4 homogeneous matrices, one frame at a time, ``L = C^-1 M C`` with
``M = Mx My Mz`` in dof order, and each bone's frame ``W = L T(parent segment) W_parent``.
The module under test uses column vectors, 3x3 rotations and is vectorised over frames,
so agreement checks the convention, not only the code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tdbn.motion.acclaim import read_amc, read_asf
from tdbn.motion.kinematics import euler_matrices, forward_kinematics, positions_from_angles


# ----------------------------------------------------------------------------- reference


def _row_rot(axis: str, degrees: float) -> np.ndarray:
    """4x4 row-vector rotation (acts as v @ R)."""
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    r = np.eye(4)
    if axis == "x":
        r[1, 1], r[1, 2], r[2, 1], r[2, 2] = c, s, -s, c
    elif axis == "y":
        r[0, 0], r[0, 2], r[2, 0], r[2, 2] = c, -s, s, c
    else:
        r[0, 0], r[0, 1], r[1, 0], r[1, 1] = c, s, -s, c
    return r


def _row_translate(t) -> np.ndarray:
    m = np.eye(4)
    m[3, :3] = t
    return m


def _row_euler(order: str, angles_by_axis: dict) -> np.ndarray:
    m = np.eye(4)
    for axis in order.lower():
        m = m @ _row_rot(axis, angles_by_axis.get(axis, 0.0))
    return m


def reference_positions(skeleton, motion) -> dict[str, np.ndarray]:
    """name -> (F, 3), computed frame by frame with plain loops."""
    out = {name: np.zeros((motion.n_frames, 3)) for name in ["root", *skeleton.bones]}
    for f in range(motion.n_frames):
        root = dict(zip(skeleton.root_order, motion.values["root"][f]))
        orient = dict(zip("xyz", skeleton.root_orientation))
        c = _row_euler(skeleton.root_axis, orient)
        m = np.eye(4)
        for key in skeleton.root_order:
            if key.startswith("R"):
                m = m @ _row_rot(key[1].lower(), root[key])
        frame = {"root": np.linalg.inv(c) @ m @ c @ _row_translate([root.get("TX", 0), root.get("TY", 0), root.get("TZ", 0)])}
        segment = {"root": np.zeros(3)}
        pending = list(skeleton.children["root"])
        while pending:
            name = pending.pop(0)
            bone = skeleton.bones[name]
            parent = skeleton.parent[name]
            c = _row_euler(bone.axis_order, dict(zip("xyz", bone.axis)))
            m = np.eye(4)
            for d, v in zip(bone.dof, motion.values[name][f]):
                m = m @ _row_rot(d[1], v)
            frame[name] = np.linalg.inv(c) @ m @ c @ _row_translate(segment[parent]) @ frame[parent]
            segment[name] = bone.direction * bone.length
            out[name][f] = (np.append(segment[name], 1.0) @ frame[name])[:3]
            pending.extend(skeleton.children[name])
        out["root"][f] = (np.array([0.0, 0.0, 0.0, 1.0]) @ frame["root"])[:3]
    return out


# ----------------------------------------------------------------------------- fixtures




@pytest.fixture(scope="module")
def subject3(cmu_root):
    s = read_asf(cmu_root / "subjects" / "03" / "03.asf")
    return s, read_amc(cmu_root / "subjects" / "03" / "03_01.amc", s)


# ----------------------------------------------------------------------------- tests


def test_shapes_and_names(skeleton, walk):
    names, positions = forward_kinematics(skeleton, walk)
    assert names == ["root", *skeleton.bones] and len(names) == 31
    assert positions.shape == (343, 31, 3) and positions.dtype == np.float64
    np.testing.assert_array_equal(positions[:, 0], walk.root[:, :3])


def test_bone_lengths_kept_every_frame(skeleton, walk, subject3):
    for skeleton, motion in ((skeleton, walk), subject3):
        names, positions = forward_kinematics(skeleton, motion)
        index = {n: j for j, n in enumerate(names)}
        for name, bone in skeleton.bones.items():
            parent_end = positions[:, index[skeleton.parent[name]]]
            span = np.linalg.norm(positions[:, index[name]] - parent_end, axis=1)
            np.testing.assert_allclose(span, bone.length * np.linalg.norm(bone.direction), rtol=0, atol=1e-9)


def test_zero_pose_is_the_rest_chain(skeleton):
    names, positions = forward_kinematics(skeleton, {})
    assert positions.shape == (1, 31, 3)
    for j, name in enumerate(names[1:], start=1):
        chain = np.zeros(3)
        bone = name
        while bone != "root":
            chain += skeleton.bones[bone].direction * skeleton.bones[bone].length
            bone = skeleton.parent[bone]
        np.testing.assert_allclose(positions[0, j], chain, atol=1e-12)
    # Explicit zeros everywhere give the same.
    channels = skeleton.channels()
    _, zero = positions_from_angles(skeleton, channels, np.zeros((4, 56)), np.zeros((4, 6)))
    np.testing.assert_allclose(zero, np.broadcast_to(positions, zero.shape), atol=1e-12)


def test_against_reference_subject3(subject3):
    skeleton, motion = subject3
    # Every frame: the plain-loop reference takes well under a second.
    names, positions = forward_kinematics(skeleton, motion)
    reference = reference_positions(skeleton, motion)
    for j, name in enumerate(names):
        np.testing.assert_allclose(positions[:, j], reference[name], rtol=0, atol=1e-6, err_msg=name)


def test_against_reference_subject2(skeleton, walk):
    motion = walk
    names, positions = forward_kinematics(skeleton, motion)
    reference = reference_positions(skeleton, motion)
    for j, name in enumerate(names):
        np.testing.assert_allclose(positions[:, j], reference[name], rtol=0, atol=1e-6, err_msg=name)


def test_feet_near_the_floor_in_a_walk(skeleton, walk):
    # A physical sanity check of the convention: the toes stay below the knees and the
    # head above the pelvis in every frame of a walk.
    names, positions = forward_kinematics(skeleton, walk)
    y = {n: positions[:, j, 1] for j, n in enumerate(names)}
    assert (y["ltoes"] < y["lfemur"]).all() and (y["rtoes"] < y["rfemur"]).all()
    assert (y["head"] > y["root"] + 5).all()
    assert abs(np.min([y["ltoes"], y["rtoes"]])) < 2.0  # the floor is near y = 0


TWO_BONE_ASF = """\
:version 1.10
:name TEST
:units
  mass 1.0
  length 1.0
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name femur
     direction 0 -1 0
     length 10
     axis 0 0 0 XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name tibia
     direction 0 -1 0
     length 5
     axis 0 0 0 XYZ
    dof rx
  end
  begin
     id 3
     name arm
     direction 1 0 0
     length 2
     axis {arm_axis} XYZ
    dof {arm_dof}
  end
:hierarchy
  begin
    root femur arm
    femur tibia
  end
"""


def _toy(tmp_path: Path, arm_axis="0 0 0", arm_dof="rx ry rz"):
    path = tmp_path / "toy.asf"
    path.write_text(TWO_BONE_ASF.format(arm_axis=arm_axis, arm_dof=arm_dof))
    return read_asf(path)


def test_hand_computed_femur_flexion(tmp_path):
    skeleton = _toy(tmp_path)
    # Rx(+90) (right-handed, column vectors) maps y to z and z to -y: the femur pointing
    # down (0,-1,0) turns to (0,0,-1), so its end is at (0,0,-10); the tibia follows
    # rigidly to (0,0,-15). A further tibia rx of 90 (total 180 about x) points the tibia
    # up (0,1,0): its end is (0,0,-10) + (0,5,0) = (0,5,-10).
    values = {"femur": np.array([[90.0, 0, 0], [90.0, 0, 0]]), "tibia": np.array([[0.0], [90.0]])}
    names, p = forward_kinematics(skeleton, values)
    j = {n: i for i, n in enumerate(names)}
    np.testing.assert_allclose(p[0, j["femur"]], [0, 0, -10], atol=1e-12)
    np.testing.assert_allclose(p[0, j["tibia"]], [0, 0, -15], atol=1e-12)
    np.testing.assert_allclose(p[1, j["tibia"]], [0, 5, -10], atol=1e-12)
    # Root translation (1,2,3) and a root RY of 90, which maps z to x: the femur's
    # (0,0,-10) becomes (-10,0,0), plus the translation.
    root = np.array([[1.0, 2.0, 3.0, 0.0, 90.0, 0.0]] * 2)
    _, q = forward_kinematics(skeleton, values, root)
    np.testing.assert_allclose(q[0, j["femur"]], [1 - 10, 2, 3], atol=1e-12)
    np.testing.assert_allclose(q[0, j["root"]], [1, 2, 3], atol=1e-12)


def test_hand_computed_axis_and_dof_order(tmp_path):
    # Axis Z 90: the bone's local x axis is the world y axis, so rx = 90 turns the arm
    # (1,0,0) about world y: Ry(90) (1,0,0) = (0,0,-1) -> end (0,0,-2).
    skeleton = _toy(tmp_path, arm_axis="0 0 90", arm_dof="rx")
    names, p = forward_kinematics(skeleton, {"arm": np.array([[90.0]])})
    np.testing.assert_allclose(p[0, names.index("arm")], [0, 0, -2], atol=1e-12)

    # dof order: the first listed rotation is applied first.
    # rx 90 then rz 90 on (1,0,0): Rx leaves it, Rz(90) takes it to (0,1,0).
    skeleton = _toy(tmp_path, arm_dof="rx ry rz")
    names, p = forward_kinematics(skeleton, {"arm": np.array([[90.0, 0.0, 90.0]])})
    np.testing.assert_allclose(p[0, names.index("arm")], [0, 2, 0], atol=1e-12)
    # rz 90 then rx 90: Rz takes (1,0,0) to (0,1,0), Rx(90) takes that to (0,0,1).
    skeleton = _toy(tmp_path, arm_dof="rz rx")
    names, p = forward_kinematics(skeleton, {"arm": np.array([[90.0, 90.0]])})
    np.testing.assert_allclose(p[0, names.index("arm")], [0, 0, 2], atol=1e-12)


def test_radians_equal_degrees(skeleton, walk):
    rad = {k: v.copy() for k, v in walk.values.items()}
    for name, v in rad.items():
        if name == "root":
            v[:, 3:] = np.radians(v[:, 3:])
        else:
            v[:] = np.radians(v)
    _, deg_pos = forward_kinematics(skeleton, walk)
    _, rad_pos = forward_kinematics(skeleton, rad, angle_unit="rad")
    np.testing.assert_allclose(rad_pos, deg_pos, atol=1e-9)


def test_positions_from_angles_matches_motion(skeleton, walk):
    channels = skeleton.channels()
    names, from_angles = positions_from_angles(skeleton, channels, walk.angles(channels), walk.root)
    _, from_motion = forward_kinematics(skeleton, walk)
    np.testing.assert_array_equal(from_angles, from_motion)
    # Without a root the skeleton sits at the origin, unrotated: same shape relative to the root
    # once the root rotation is undone.
    _, centred = positions_from_angles(skeleton, channels, walk.angles(channels))
    np.testing.assert_array_equal(centred[:, 0], 0.0)
    r = euler_matrices("xyz", np.radians(walk.root[:, 3:]))
    relative = from_motion - from_motion[:, :1]
    np.testing.assert_allclose(np.einsum("fji,fkj->fki", r, relative), centred, atol=1e-9)


def test_translation_and_length_dof(tmp_path):
    skeleton = _toy(tmp_path, arm_dof="tx ty l")
    names, p = forward_kinematics(skeleton, {"arm": np.array([[1.0, 2.0, 3.0]])})
    # Start shifted by (1,2,0), length 2 + 3 along (1,0,0).
    np.testing.assert_allclose(p[0, names.index("arm")], [1 + 5, 2, 0], atol=1e-12)


def test_bad_shapes(skeleton):
    with pytest.raises(ValueError):
        forward_kinematics(skeleton, {"lfemur": np.zeros((3, 2))})
    with pytest.raises(ValueError):
        forward_kinematics(skeleton, {"lfemur": np.zeros((3, 3)), "ltibia": np.zeros((4, 1))})
    with pytest.raises(KeyError):
        forward_kinematics(skeleton, {"tail": np.zeros((3, 1))})
    with pytest.raises(KeyError):
        positions_from_angles(skeleton, ["tail.rx"], np.zeros((2, 1)))
