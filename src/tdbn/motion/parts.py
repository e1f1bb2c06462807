"""The body parts of the model (five, and the root's own) and which joints belong to each.

The bottom RBM is block-sparse: each visible channel connects only to the hidden units
of its joint's part. An experiment says which joint is in which part with ``parts:``,
either a preset name or a mapping ``part -> [joint names]``:

* ``cmu_asf``: the bone names of CMU's ASF skeletons (``lfemur``, ``rtibia``, ...);
* ``cmu_asf_root``: the same with the root's channels (``root: velocity``) a sixth part;
* ``cmu_bvh``: the joint names of the common BVH conversion of the CMU database
  (``LeftUpLeg``, ``LeftLeg``, ``LeftFoot``, ...; root ``Hips``).

A joint with channels that no part names is an error the dataset reports by name.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

#: The body parts. ``root`` is a sixth part for the root's own motion (``root: velocity``)
#: that only the ``cmu_asf_root`` preset (or a mapping) fills; in the thesis's layout the
#: root's channels are the trunk's, and a part without channels has no hidden units.
PARTS = ("left_leg", "right_leg", "left_arm", "right_arm", "trunk", "root")

#: The joint whose channels are the root's own motion, in every preset.
ROOT_JOINT = "root"

PRESETS: dict[str, dict[str, tuple[str, ...]]] = {
    "cmu_asf": {
        "left_leg": ("lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes"),
        "right_leg": ("rhipjoint", "rfemur", "rtibia", "rfoot", "rtoes"),
        "left_arm": ("lclavicle", "lhumerus", "lradius", "lwrist", "lhand", "lfingers", "lthumb"),
        "right_arm": ("rclavicle", "rhumerus", "rradius", "rwrist", "rhand", "rfingers", "rthumb"),
        # ``root`` is the trunk's too: the root's own motion (root: velocity) is trunk channels
        "trunk": ("root", "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head"),
    },
    "cmu_bvh": {
        "left_leg": ("LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"),
        "right_leg": ("RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"),
        "left_arm": ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1",
                     "LThumb"),
        "right_arm": ("RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightFingerBase",
                      "RightHandIndex1", "RThumb"),
        "trunk": ("root", "Hips", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"),
    },
}
# The root's six channels as a part of their own, the trunk keeping its bones.
PRESETS["cmu_asf_root"] = {**PRESETS["cmu_asf"], "trunk": PRESETS["cmu_asf"]["trunk"][1:], "root": ("root",)}
DEFAULT_PRESET = "cmu_asf"


def part_table(parts: str | Mapping[str, Sequence[str]] = DEFAULT_PRESET) -> dict[str, int]:
    """Joint name -> index into :data:`PARTS`, from a preset name or a ``part -> joints`` mapping.

    Raises ValueError for an unknown preset or part, or a joint listed in two parts.
    """
    if isinstance(parts, str):
        if parts not in PRESETS:
            raise ValueError(f"unknown parts preset {parts!r}; give one of {', '.join(PRESETS)} "
                             "or a mapping part -> joint names")
        parts = PRESETS[parts]
    table: dict[str, int] = {}
    for part, joints in parts.items():
        if part not in PARTS:
            raise ValueError(f"unknown body part {part!r}; the parts are {', '.join(PARTS)}")
        for joint in joints:
            if table.setdefault(joint, PARTS.index(part)) != PARTS.index(part):
                raise ValueError(f"joint {joint!r} is in two parts ({PARTS[table[joint]]} and {part})")
    return table


def side(joint: str) -> str:
    """``"left"``, ``"right"`` or ``"trunk"``: which side's colour a joint is drawn in, by the presets'
    names; a link bone of a BVH skeleton (``Parent-Child``) takes its child's, an unknown joint the trunk's."""
    joint = joint.rsplit("-", 1)[-1]
    for preset in PRESETS.values():
        for part, joints in preset.items():
            if joint in joints:
                return "trunk" if part in ("trunk", "root") else part.split("_")[0]
    return "trunk"
