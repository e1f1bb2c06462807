"""Root placement (tdbn.motion.root) on the real CMU clips: ground contact, the root's own motion."""

from __future__ import annotations

import numpy as np
import pytest

from tdbn.motion.acclaim import read_amc
from tdbn.motion.export import root_pose
from tdbn.motion.root import (
    ROOT_CHANNELS,
    foot_skate,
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
    # the same motion, moved and turned: the feet skate exactly as much and stay as high
    assert foot_skate(skeleton, channels, angles, track, 40) == pytest.approx(foot_skate(skeleton, channels, angles, root, 40))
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


def test_foot_skate_of_a_treadmill_walk_is_the_walking_speed(cmu_root, skeleton):
    channels, angles, root = _clip(cmu_root, skeleton, "02_01")
    real = foot_skate(skeleton, channels, angles, root, 40)
    treadmill = foot_skate(skeleton, channels, angles, ground_contact(skeleton, channels, angles), 40)
    pace = path_length(skeleton, root) / (len(root) / 40)
    assert real < 0.3 * pace
    assert treadmill > 0.8 * pace
