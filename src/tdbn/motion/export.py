"""Export motion for other tools: AMC (beside a copy of its ASF) and BVH.

Root convention (shared with :mod:`tdbn.render.animation`)
---------------------------------------------------
The thesis's model generates the 56 joint angles only, not the root. Exported generated
motion is placed by :func:`tdbn.motion.root.place_root`, which holds the root
horizontally still ("on a treadmill") and sets its height each frame so that the lowest
foot touches the ground (or integrates the root's learned motion, ``root: velocity``).
The held root here: ``TX = TZ = 0``, ``TY`` = the mean pelvis
height of the training frames, and the rotation ``RX, RZ`` = the mean of the training
frames' root ``RX`` and ``RZ`` (the pelvis's mean forward/sideways tilt) with
``RY = 0`` (no heading), so the figure faces ``+z``, the direction the ASF rest pose
faces (its feet point along ``+z``). :func:`root_pose` computes that from root values,
:func:`root_pose_from_clips` from the experiment's clips (the exact training frames:
each clip's ``start:stop`` at the model rate), :func:`held_root` turns it into the
``(T, 6)`` root track.

AMC
---
:func:`export_amc` writes ``<name>.amc`` and copies the ASF to ``<name>.asf`` beside it
(one ASF per AMC: players that look for a same-named skeleton find it, and each
pipeline rule owns its own outputs); the ``#!OML:ASF`` header names the copy by its
file name. Numbers are written exactly (``repr``), so reading the file back with
:func:`tdbn.motion.acclaim.read_amc` gives the angles bit for bit.

BVH
---
:func:`export_bvh` writes the ASF hierarchy as a BVH file, in ASF length units:

* ``ROOT root`` with ``OFFSET 0 0 0`` and ``CHANNELS 6 Xposition Yposition Zposition
  Zrotation Yrotation Xrotation``; one ``JOINT`` per ASF bone, placed where the bone
  *starts*, with ``CHANNELS 3 Zrotation Yrotation Xrotation`` (bones without DOF too,
  always zero, which every reader accepts); an ``End Site`` where each leaf bone ends.
* The ``OFFSET`` of bone B's joint is its parent bone's ``direction * length`` (B
  starts where its parent ends); the root's children have offset 0. The End Site of a
  leaf B has offset ``direction_B * length_B``.
* The rotation of B's joint is the ASF local rotation ``L_B = C_B M_B C_B^-1`` (the
  ``axis`` matrix folded in), so the joint's world rotation is the ASF's ``G_B`` and it
  rotates B's segment (the offsets of B's children) exactly as the ASF does; the root's
  is ``G_root = C_o M_root C_o^-1``. Each rotation matrix is converted to the declared
  channel order: ``Zrotation Yrotation Xrotation`` means ``R = Rz Ry Rx`` (the BVH
  convention: channels compose left to right, column vectors). That is the order CMU's
  ``dof rx ry rz`` composes in, so a bone whose ``axis`` is zero gets its AMC values
  back. Gimbal lock (``|Y| = 90``) is handled (``X = 0``, ``Z`` takes the whole turn),
  and from frame to frame the equivalent Euler triple nearest the previous frame is
  chosen (2-pi unwrapping included), so the curves are continuous for players that
  interpolate.

Joint positions computed from the BVH by any reader equal
:func:`tdbn.motion.kinematics.forward_kinematics` (tests: to 1e-6 on CMU clips and random poses).
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tdbn.motion.acclaim import ROOT, AcclaimError, Motion, Skeleton, read_amc, read_asf, values_from_angles, write_amc
from tdbn.files import atomic_output, atomic_write_bytes
from tdbn.motion.kinematics import euler_matrices

__all__ = [
    "RootPose",
    "root_pose",
    "root_pose_from_motions",
    "root_pose_from_clips",
    "held_root",
    "export_amc",
    "export_bvh",
    "bvh_text",
    "local_rotations",
    "euler_from_matrices",
    "BVH_ROTATION_ORDER",
]

BVH_ROTATION_ORDER = "ZYX"  # channel order: Zrotation Yrotation Xrotation, R = Rz Ry Rx
_AXES = "XYZ"


# --------------------------------------------------------------------------- the root


@dataclass(frozen=True)
class RootPose:
    """A root held still: height ``TY`` and rotation ``(RX, RY, RZ)`` in degrees."""

    height: float
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = ""

    def describe(self) -> str:
        rx, ry, rz = self.rotation
        where = f" from {self.source}" if self.source else ""
        return f"root held at TY = {self.height:.4f}, RX RY RZ = {rx:.3f} {ry:.3f} {rz:.3f}{where}"


def root_pose(skeleton: Skeleton, roots: Sequence[np.ndarray] | np.ndarray, source: str = "") -> RootPose:
    """The held root of the convention: mean TY, mean RX and RZ, RY = 0, over all frames given.

    ``roots`` is one (F, 6) array or a list of them, in ``skeleton.root_order``, degrees.
    """
    if isinstance(roots, np.ndarray):
        roots = [roots]
    stacked = np.concatenate([np.asarray(r, dtype=np.float64).reshape(-1, len(skeleton.root_order)) for r in roots])
    if stacked.shape[0] == 0:
        raise ValueError("no root frames to average")
    mean = stacked.mean(axis=0)
    order = skeleton.root_order

    def value(channel: str) -> float:
        return float(mean[order.index(channel)]) if channel in order else 0.0

    return RootPose(height=value("TY"), rotation=(value("RX"), 0.0, value("RZ")), source=source)


def root_pose_from_motions(skeleton: Skeleton, motions: Sequence[Motion],
                           crops: Sequence[tuple[int, int | None, int]] | None = None) -> RootPose:
    """:func:`root_pose` over motions, each cropped to ``frames[start:stop:step]`` if ``crops`` is given."""
    roots = []
    for k, motion in enumerate(motions):
        root = motion.root
        if motion.angle_unit == "rad":
            rotational = np.array([c.startswith("R") for c in skeleton.root_order])
            root = np.where(rotational, np.degrees(root), root)
        if crops is not None:
            start, stop, step = crops[k]
            root = root[start:stop:step]
        roots.append(root)
    return root_pose(skeleton, roots, source=", ".join(Path(m.path).name for m in motions))


def root_pose_from_clips(cmu_root: str | os.PathLike, clips: Sequence[Mapping[str, Any]], fps: float = 40.0,
                         source_fps: float = 120.0) -> RootPose:
    """The held root over an experiment's training frames (config ``clips``: asf, amc, start, stop)."""
    from tdbn.motion import cmu
    from tdbn.motion.dataset import frame_step

    step = frame_step(source_fps, fps)
    motions, crops, skeleton = [], [], None
    for clip in clips:
        asf = cmu.require(Path(cmu_root), clip["asf"], clip.get("asf_sha256"))
        amc = cmu.require(Path(cmu_root), clip["amc"], clip.get("sha256"))
        clip_skeleton = read_asf(asf)
        skeleton = skeleton or clip_skeleton
        motions.append(read_amc(amc, clip_skeleton))
        crops.append((int(clip.get("start") or 0), clip.get("stop"), step))
    if skeleton is None:
        raise ValueError("no clips")
    return root_pose_from_motions(skeleton, motions, crops)


def held_root(skeleton: Skeleton, n_frames: int, pose: RootPose | None) -> np.ndarray:
    """(T, len(root_order)) root values of the convention; ``pose`` None is the origin, no rotation."""
    order = skeleton.root_order
    root = np.zeros((n_frames, len(order)))
    if pose is not None:
        fixed = {"TX": 0.0, "TY": pose.height, "TZ": 0.0,
                 "RX": pose.rotation[0], "RY": pose.rotation[1], "RZ": pose.rotation[2]}
        for k, channel in enumerate(order):
            root[:, k] = fixed.get(channel, 0.0)
    return root


# --------------------------------------------------------------------------- AMC


def _copy(source: Path, target: Path) -> None:
    with atomic_output(target) as tmp:
        shutil.copyfile(source, tmp)


def export_amc(path: str | os.PathLike, skeleton: Skeleton, asf_path: str | os.PathLike, channels: Sequence[str],
               angles: np.ndarray, root_height: float | RootPose | np.ndarray,
               root_rotation: Sequence[float] = (0.0, 0.0, 0.0), *, copy_asf: bool = True) -> tuple[Path, Path]:
    """Write generated joint angles as ``path`` (an AMC), with the ASF copied beside it.

    ``angles`` (T, C) degrees, one column per ``channels`` entry ("bone.dof"); channels
    not given are 0. ``root_height`` is a (T, 6) root track in ``root_order`` (as
    :func:`tdbn.motion.root.place_root` gives), or the root is held (see the module doc):
    ``root_height`` is TY (or a :class:`RootPose`, which then gives the rotation too),
    ``root_rotation`` RX RY RZ.
    The ASF ``asf_path`` is copied to ``path`` with suffix ``.asf`` (``copy_asf``
    False: not copied, the header names ``asf_path`` as given). Both files are written
    atomically. Returns ``(amc_path, asf_path_named_in_the_header)``.
    """
    path = Path(path)
    angles = np.asarray(angles, dtype=np.float64)
    if isinstance(root_height, np.ndarray):
        root = root_height
    else:
        pose = root_height if isinstance(root_height, RootPose) else RootPose(
            float(root_height), tuple(float(v) for v in root_rotation))
        root = held_root(skeleton, angles.shape[0] if angles.ndim == 2 else 0, pose)
    values = values_from_angles(skeleton, list(channels), angles, root)
    if copy_asf:
        asf_target = path.with_suffix(".asf")
        if Path(asf_path).resolve() != asf_target.resolve():
            _copy(Path(asf_path), asf_target)
        header = asf_target.name
    else:
        asf_target = Path(asf_path)
        header = str(asf_path)
    write_amc(path, values, skeleton, asf_path=header)
    return path, asf_target


# --------------------------------------------------------------------------- rotations


def _static(order: str, angles_deg: np.ndarray) -> np.ndarray:
    """(3, 3) of an ASF axis / root orientation: angles (x, y, z) in degrees composed in ``order``."""
    by_axis = dict(zip("xyz", np.radians(np.asarray(angles_deg, dtype=np.float64))))
    order = order.lower()
    return euler_matrices(order, np.array([[by_axis[a] for a in order]]))[0]


def local_rotations(skeleton: Skeleton, values: Mapping[str, np.ndarray], angle_unit: str = "deg"
                    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Root translation (F, 3) and every joint's BVH local rotation (F, 3, 3).

    ``rotations["root"] = C_o M_root C_o^-1``; ``rotations[bone] = C M C^-1`` (identity
    for a bone without rotational dof). Raises :class:`AcclaimError` for translation or
    length dof, which the BVH of this module does not carry.
    """
    to_rad = np.radians if angle_unit == "deg" else np.asarray
    n_frames = None
    for name, array in values.items():
        n_frames = np.asarray(array).shape[0]
        break
    if n_frames is None:
        raise ValueError("no values")
    rotations: dict[str, np.ndarray] = {}
    order = skeleton.root_order
    root = values.get(ROOT)
    translation = np.zeros((n_frames, 3))
    c_o = _static(skeleton.root_axis, skeleton.root_orientation)
    if root is None:
        rotations[ROOT] = np.broadcast_to(np.eye(3), (n_frames, 3, 3)).copy()
    else:
        root = np.asarray(root, dtype=np.float64)
        rot = [(ch[1].lower(), k) for k, ch in enumerate(order) if ch.startswith("R")]
        m = euler_matrices("".join(a for a, _ in rot), to_rad(root[:, [k for _, k in rot]]))
        rotations[ROOT] = c_o @ m @ c_o.T
        for column, channel in enumerate(("TX", "TY", "TZ")):
            if channel in order:
                translation[:, column] = root[:, order.index(channel)]
    for name, bone in skeleton.bones.items():
        bad = [d for d in bone.dof if not d.startswith("r")]
        if bad:
            raise AcclaimError(skeleton.path, None, f"rotational dof only for BVH export (bone {name})",
                               " ".join(bad))
        array = values.get(name)
        if array is None or not bone.dof:
            rotations[name] = np.broadcast_to(np.eye(3), (n_frames, 3, 3)).copy()
            continue
        array = np.asarray(array, dtype=np.float64)
        c = _static(bone.axis_order, bone.axis)
        m = euler_matrices("".join(d[1] for d in bone.dof), to_rad(array))
        rotations[name] = c @ m @ c.T
    return translation, rotations


def euler_from_matrices(order: str, rotation_f33: np.ndarray, *, continuous: bool = True) -> np.ndarray:
    """(F, 3) angles in radians, one per letter of ``order``, with ``R = R_o0 R_o1 R_o2``.

    ``order`` is a permutation of "XYZ" (the BVH channel order: the first channel is the
    outermost rotation). The middle angle is in [-pi/2, pi/2] for the canonical solution;
    at gimbal lock (its cosine below 1e-8) the last angle is set to 0. With
    ``continuous``, each frame takes, of the two equivalent triples and their 2-pi
    shifts, the one nearest the previous frame.
    """
    r = np.asarray(rotation_f33, dtype=np.float64)
    i, j, k = (_AXES.index(a) for a in order.upper())
    s = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for cyclic orders (XYZ, YZX, ZXY)
    cos_b = np.hypot(r[:, i, i], r[:, i, j])
    b = np.arctan2(s * r[:, i, k], cos_b)
    a = np.arctan2(-s * r[:, j, k], r[:, k, k])
    c = np.arctan2(-s * r[:, i, j], r[:, i, i])
    locked = cos_b < 1e-8
    if np.any(locked):
        c = np.where(locked, 0.0, c)
        a = np.where(locked, np.arctan2(s * r[:, k, j], r[:, j, j]), a)
    out = np.stack([a, b, c], axis=1)
    if continuous and len(out) > 1:
        out = _make_continuous_joints(out[:, None, :])[:, 0, :]
    return out


def _make_continuous_joints(angles_fj3: np.ndarray) -> np.ndarray:
    """Per joint and frame, the equivalent triple (a, b, c) or (a + pi, pi - b, c + pi), shifted by
    multiples of 2 pi, nearest the previous frame's; (F, J, 3), vectorised over the joints."""
    two_pi = 2.0 * math.pi
    out = angles_fj3.copy()
    alt = np.stack([angles_fj3[..., 0] + math.pi, math.pi - angles_fj3[..., 1], angles_fj3[..., 2] + math.pi],
                   axis=-1)
    previous = out[0]
    for f in range(1, out.shape[0]):
        a = angles_fj3[f] - two_pi * np.round((angles_fj3[f] - previous) / two_pi)
        b = alt[f] - two_pi * np.round((alt[f] - previous) / two_pi)
        use_b = np.sum((b - previous) ** 2, axis=-1) < np.sum((a - previous) ** 2, axis=-1)
        previous = np.where(use_b[:, None], b, a)
        out[f] = previous
    return out


# --------------------------------------------------------------------------- BVH


def _fmt(values: Sequence[float], decimals: int = 6) -> str:
    tiny = 0.5 * 10.0 ** -decimals
    return " ".join(f"{(0.0 if abs(v) < tiny else v):.{decimals}f}" for v in values)


def _hierarchy_lines(skeleton: Skeleton, order: str, decimals: int) -> tuple[list[str], list[str]]:
    """The HIERARCHY section's lines and the joints in channel order (root first, depth first)."""
    rotation_channels = " ".join(f"{a}rotation" for a in order)
    lines = ["HIERARCHY", f"ROOT {ROOT}", "{", "\tOFFSET 0 0 0",
             f"\tCHANNELS 6 Xposition Yposition Zposition {rotation_channels}"]
    joints = [ROOT]

    def emit(name: str, offset: np.ndarray, depth: int) -> None:
        tab = "\t" * depth
        bone = skeleton.bones[name]
        lines.append(f"{tab}JOINT {name}")
        lines.append(f"{tab}{{")
        lines.append(f"{tab}\tOFFSET {_fmt(offset, decimals)}")
        lines.append(f"{tab}\tCHANNELS 3 {rotation_channels}")
        joints.append(name)
        segment = np.asarray(bone.direction, dtype=np.float64) * bone.length
        kids = skeleton.children.get(name, [])
        if kids:
            for kid in kids:
                emit(kid, segment, depth + 1)
        else:
            lines.append(f"{tab}\tEnd Site")
            lines.append(f"{tab}\t{{")
            lines.append(f"{tab}\t\tOFFSET {_fmt(segment, decimals)}")
            lines.append(f"{tab}\t}}")
        lines.append(f"{tab}}}")

    for kid in skeleton.children.get(ROOT, []):
        emit(kid, np.zeros(3), 1)
    lines.append("}")
    return lines, joints


def bvh_text(skeleton: Skeleton, values: Mapping[str, np.ndarray], *, frame_time: float = 0.025,
             angle_unit: str = "deg", decimals: int = 8, order: str = BVH_ROTATION_ORDER) -> str:
    """The BVH file's text for per-bone values (``Motion.values`` layout, root included)."""
    translation_f3, rotations = local_rotations(skeleton, values, angle_unit)
    lines, joints = _hierarchy_lines(skeleton, order, decimals)
    stacked = np.stack([rotations[name] for name in joints], axis=1)  # (F, J, 3, 3)
    n_frames, n_joints = stacked.shape[:2]
    euler = euler_from_matrices(order, stacked.reshape(-1, 3, 3), continuous=False).reshape(n_frames, n_joints, 3)
    if n_frames > 1:
        euler = _make_continuous_joints(euler)
    table = np.concatenate([translation_f3, np.degrees(euler).reshape(n_frames, -1)], axis=1)
    table = np.where(np.abs(table) < 0.5 * 10.0 ** -decimals, 0.0, table)  # no "-0.000"
    row = " ".join([f"%.{decimals}f"] * table.shape[1])
    lines += ["MOTION", f"Frames: {n_frames}", f"Frame Time: {frame_time:.10g}"]
    lines.extend(row % tuple(r) for r in table.tolist())
    return "\n".join(lines) + "\n"


def export_bvh(path: str | os.PathLike, skeleton: Skeleton, values: Mapping[str, np.ndarray] | Motion | None = None,
               *, channels: Sequence[str] | None = None, angles: np.ndarray | None = None,
               root: np.ndarray | RootPose | None = None, frame_time: float = 0.025, decimals: int = 8,
               angle_unit: str = "deg") -> Path:
    """Write a BVH file of the skeleton's motion, atomically; returns the path.

    Give either ``values`` (a :class:`Motion` or a dict bone -> (F, n_dof) with
    ``"root"``) or ``channels`` + ``angles`` (T, C) with ``root`` (a (T, 6) track in
    ``root_order``, a :class:`RootPose` to hold, or None for the origin). Angles in
    degrees unless ``angle_unit="rad"`` (a Motion knows its own); ``frame_time`` in
    seconds (0.025 is the model's 40 fps; 1/120 for CMU AMC files); ``decimals`` per
    number (8 keeps joint positions within 1e-7 of the exact ones).
    """
    if isinstance(values, Motion):
        angle_unit = values.angle_unit
        values = values.values
    if values is None:
        if channels is None or angles is None:
            raise ValueError("give values, or channels and angles")
        angles = np.asarray(angles, dtype=np.float64)
        if isinstance(root, RootPose) or root is None:
            root = held_root(skeleton, angles.shape[0], root if isinstance(root, RootPose) else None)
        values = values_from_angles(skeleton, list(channels), angles, root)
    text = bvh_text(skeleton, values, frame_time=frame_time, angle_unit=angle_unit, decimals=decimals)
    return atomic_write_bytes(path, text.encode("ascii"))
