"""Motion measured as the field measures it: generated motion against its training clip.

Pure numpy (and SciPy's filters) on arrays; nothing here reads a file. The angle
measures take (T, D) frames of one motion, the foot measures (T, 2, J, 3) positions of
each foot's joints. Every measure says which published definition it follows and where
it departs from it:

* :func:`npss`: Normalised Power Spectrum Similarity (Gopalakrishnan et al., CVPR 2019),
  as the LaFAN1 benchmark computes it (ubisoft-laforge-animation-dataset,
  ``lafan1/benchmarks.py``, ``fast_npss``), on windows of the training clip's length.
* :func:`power_spectrum`, :func:`power_spectrum_entropy`, :func:`power_spectrum_kl`:
  as motion-transformer defines them (eth-ait/motion-transformer,
  ``metrics/distribution_metrics.py``; Aksan et al., 3DV 2021).
* :func:`periodic_amplitude`, :func:`periodic_amplitude_ratio`: the std of the gait's
  harmonics 1-4 per channel, each signal at its own period (this project's measure).
* :func:`foot_contact`, :func:`foot_skating_share`, :func:`foot_slide_speeds`: contact
  per foot and the skating share as guided-motion-diffusion counts it
  (``calculate_skating_ratio``; Karunratanakul et al., ICCV 2023), with its metre
  thresholds in the skeleton's units.
* :func:`rbm_roundtrip`: frames encoded and decoded by a bottom RBM in mean field.
* :func:`foot_slide_under_noise`: how far per-frame noise on some angles alone moves the
  slide speed and the skating share (a yardstick for the foot measures, not a measure of
  a model).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "CONTACT_HEIGHT_M", "GROUND_WINDOW_S", "HARMONICS", "MIN_PERIODIC_STD_DEGREES", "SKATE_SPEED_M_S",
    "SKATE_WINDOW_S", "FootTracks", "foot_contact", "foot_tracks", "foot_skating_share", "foot_slide_speeds",
    "foot_slide_speed_ratio", "foot_slide_under_noise",
    "metres_per_unit", "npss", "periodic_amplitude", "periodic_amplitude_ratio", "power_spectrum",
    "power_spectrum_entropy", "power_spectrum_kl", "rbm_roundtrip", "steady_half", "windows",
]

# ----------------------------------------------------------------------------- windows


def steady_half(run_td: np.ndarray) -> np.ndarray:
    """The second half of a run (T, ...) -> (T - T // 2, ...): where a held gait has settled."""
    run_td = np.asarray(run_td)
    return run_td[run_td.shape[0] // 2:]


def windows(x_td: np.ndarray, length: int) -> np.ndarray:
    """(T, D) -> (N, length, D): the ``N = T // length`` consecutive, non-overlapping windows
    from the first frame (the remainder at the end is left out)."""
    x_td = np.asarray(x_td, dtype=float)
    count = x_td.shape[0] // length
    if length < 1 or count < 1:
        raise ValueError(f"{x_td.shape[0]} frames hold no window of {length} frames")
    return x_td[: count * length].reshape(count, length, *x_td.shape[1:])


# ----------------------------------------------------------------------------- NPSS


def _power(windows_ntd: np.ndarray) -> np.ndarray:
    """(N, T, D) -> (N, T, D): ``|X_f|^2`` of each window's channels over the T FFT
    frequencies, after each window's mean is taken out of each channel.

    Both sources below keep the mean (the f = 0 bin): they measure joint positions or
    global rotations, whose mean is large in every clip. Here the frames are angles
    normalised over the training set, and a single-clip experiment's training clip has
    mean exactly 0: its f = 0 bin is empty, so a generated window a fraction of a std
    off in a channel puts all that mass at f = 0, which the cumulative EMD then carries
    through every frequency and the KL weighs by ``log(p / 1e-8)``. The mean offset
    would outweigh the spectrum's shape; the spectra compared here are of the motion
    about its mean, and the offset is measured apart (``nearest_training_rms_mean``).
    """
    x = np.asarray(windows_ntd, dtype=float)
    return np.abs(np.fft.fft(x - x.mean(axis=1, keepdims=True), axis=1)) ** 2


def npss(reference_ntd: np.ndarray, generated_ntd: np.ndarray) -> float:
    """NPSS of generated windows against reference windows, both (N, T, D) (or (T, D)).

    Per window and channel, the power spectrum over the T frequencies of the discrete
    Fourier transform along time is normalised to sum 1 and accumulated into a
    cumulative distribution ``C[f]``; the earth mover's distance between the two is
    ``emd = sum_f |C_gen[f] - C_ref[f]|``; NPSS is the mean of ``emd`` over windows and
    channels weighted by the reference's total power (0: the same spectra; a reference
    (T, D) is compared with every generated window).

    Follows LaFAN1's ``fast_npss`` (the full FFT, the EMD as the L1 distance of the
    cumulative sums over all T bins, the power-weighted average; so NPSS grows with T)
    with two departures: the power is the squared magnitude ``|X_f|^2`` of each
    coefficient, as Gopalakrishnan et al. define the power spectrum, where ``fast_npss``
    squares the real part alone (which changes when a periodic signal is shifted in
    time); and each window's mean is taken out first (:func:`_power` says why).
    Channels with no reference power (a joint that never moves in training) have no
    spectrum to compare and weigh 0 in LaFAN1's average: they are left out here rather
    than divided by 0.
    """
    reference = np.asarray(reference_ntd, dtype=float)
    generated = np.asarray(generated_ntd, dtype=float)
    if generated.ndim == 2:
        generated = generated[None]
    if reference.ndim == 2:
        reference = np.broadcast_to(reference[None], generated.shape)
    if reference.shape != generated.shape:
        raise ValueError(f"NPSS compares windows of one shape, got {reference.shape} and {generated.shape}")
    power_ref, power_gen = _power(reference), _power(generated)
    total_ref, total_gen = power_ref.sum(axis=1), power_gen.sum(axis=1)  # (N, D)
    used = total_ref > 0
    if not used.any():
        raise ValueError("the reference has no power in any channel")
    # a generated channel that does not move is as far as it can be: all its mass at f = 0
    cdf_gen = np.where(total_gen[:, None] > 0, np.cumsum(power_gen, axis=1)
                       / np.where(total_gen > 0, total_gen, 1.0)[:, None], 1.0)
    cdf_ref = np.cumsum(power_ref, axis=1) / np.where(used, total_ref, 1.0)[:, None]
    emd = np.abs(cdf_gen - cdf_ref).sum(axis=1)  # (N, D)
    return float(np.average(emd[used], weights=total_ref[used]))


# ----------------------------------------------------------------------------- power spectra

#: motion-transformer's floor on the summed power, so that every frequency has some mass.
SPECTRUM_FLOOR = 1e-8


def power_spectrum(windows_ntd: np.ndarray) -> np.ndarray:
    """(N, T, D) windows (or one (T, D)) -> (T, D): each channel's power spectrum over the
    T FFT frequencies, summed over the windows, plus :data:`SPECTRUM_FLOOR`, normalised to
    sum 1 over frequency (motion-transformer's ``power_spectrum``, which takes its
    windows as (N, D, T, 3)). Departure: each window's mean is taken out first
    (:func:`_power` says why)."""
    x = np.asarray(windows_ntd, dtype=float)
    if x.ndim == 2:
        x = x[None]
    power = _power(x).sum(axis=0) + SPECTRUM_FLOOR
    return power / power.sum(axis=0, keepdims=True)


def power_spectrum_entropy(spectrum_td: np.ndarray) -> float:
    """Mean over channels of ``-sum_f p_f log p_f`` of a :func:`power_spectrum` (nats;
    motion-transformer's ``ps_entropy``, averaged over channels as its evaluation does)."""
    p = np.asarray(spectrum_td, dtype=float)
    return float(np.mean(-np.sum(p * np.log(p), axis=0)))


def power_spectrum_kl(from_td: np.ndarray, to_td: np.ndarray) -> float:
    """``KL(from || to)``: mean over channels of ``sum_f p_f log(p_f / q_f)`` of two
    :func:`power_spectrum` of one shape (nats; motion-transformer's ``ps_kld``, averaged
    over channels). Not symmetric: the study reports both directions."""
    p, q = np.asarray(from_td, dtype=float), np.asarray(to_td, dtype=float)
    if p.shape != q.shape:
        raise ValueError(f"power spectra of different shapes: {p.shape} and {q.shape}")
    return float(np.mean(np.sum(p * np.log(p / q), axis=0)))


# ----------------------------------------------------------------------------- periodic amplitude

#: The gait harmonics a channel's periodic part is made of.
HARMONICS = 4
#: A channel counts when its training harmonic part swings at least this much (std, degrees):
#: below it a channel's variance in a three-cycle clip is mostly trend and stride-to-stride noise.
MIN_PERIODIC_STD_DEGREES = 2.0


def periodic_amplitude(x_td: np.ndarray, period_frames: float, harmonics: int = HARMONICS) -> np.ndarray:
    """(T, D) frames -> (D,): the std of each channel's periodic part over one period.

    Least squares per channel on ``1, t`` and ``a_k cos(2 pi k t / P) + b_k sin(2 pi k t / P)``
    for ``k = 1..harmonics`` (``P = period_frames``); the periodic part is the fitted
    harmonic terms alone (the constant and the linear trend are fitted beside them and
    left out), and its std over a whole period is ``sqrt(sum_k (a_k^2 + b_k^2) / 2)``
    (over the frames themselves it would depend on where a partial last cycle ends). For
    a sinusoid of amplitude ``A`` it is ``A / sqrt(2)``.
    """
    x_td = np.asarray(x_td, dtype=float)
    if x_td.ndim == 1:
        x_td = x_td[:, None]
    if not np.isfinite(period_frames) or period_frames <= 0:
        raise ValueError(f"a periodic amplitude needs a period, got {period_frames}")
    t = np.arange(x_td.shape[0], dtype=float)
    phase = 2 * np.pi * np.outer(t, np.arange(1, harmonics + 1)) / period_frames
    trend = np.column_stack([np.ones_like(t), t - t.mean()])
    design = np.hstack([trend, np.cos(phase), np.sin(phase)])
    if x_td.shape[0] < design.shape[1]:
        raise ValueError(f"{x_td.shape[0]} frames are too few to fit {design.shape[1]} terms")
    coefficients, *_ = np.linalg.lstsq(design, x_td, rcond=None)
    return np.sqrt(0.5 * np.sum(coefficients[2:] ** 2, axis=0))


@dataclass(frozen=True)
class AmplitudeRatio:
    """Per channel periodic amplitudes (D,) and the channels that count; ``ratio`` (D,) is
    NaN where a channel does not count."""

    training: np.ndarray
    generated: np.ndarray
    included: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        return np.where(self.included, self.generated / np.where(self.included, self.training, 1.0), np.nan)

    def summary(self) -> dict[str, float]:
        """``min``, ``median``, ``max`` of the ratio over the channels that count, and their number."""
        ratio = self.ratio[self.included]
        if ratio.size == 0:
            return {"min": np.nan, "median": np.nan, "max": np.nan, "channels": 0}
        # NaN (a generated motion without a period) stays NaN in all three
        return {"min": float(np.min(ratio)), "median": float(np.median(ratio)), "max": float(np.max(ratio)),
                "channels": int(ratio.size)}


def periodic_amplitude_ratio(training_td: np.ndarray, training_period_frames: float, generated_td: np.ndarray,
                             generated_period_frames: float,
                             min_std: float = MIN_PERIODIC_STD_DEGREES) -> AmplitudeRatio:
    """Generated over training periodic amplitude (:func:`periodic_amplitude`), each motion
    at its own period, in degrees; a channel counts when its training amplitude is at least
    ``min_std``. 1 means the gait swings each joint as far as in training."""
    training = periodic_amplitude(training_td, training_period_frames)
    generated = periodic_amplitude(generated_td, generated_period_frames)
    return AmplitudeRatio(training, generated, training >= min_std)


# ----------------------------------------------------------------------------- feet

#: guided-motion-diffusion's ``calculate_skating_ratio`` thresholds, in metres and seconds:
#: a foot is low within 5 cm of the ground, and skates faster than 0.5 m/s, in the frame
#: and on average over 5 frames at its 20 fps (0.25 s).
CONTACT_HEIGHT_M = 0.05
SKATE_SPEED_M_S = 0.5
SKATE_WINDOW_S = 0.25
#: The ground under a foot: its lowest height within this many seconds around the frame.
GROUND_WINDOW_S = 2.0


def metres_per_unit(length_unit: float) -> float:
    """Metres in one length unit of an ASF skeleton whose ``:units length`` is ``length_unit``:
    the CMU files give lengths in inches times that factor, so one unit is ``0.0254 /
    length_unit`` m (``length 0.45``: 1/0.45 inch, 5.64 cm)."""
    return 0.0254 / float(length_unit)


@dataclass(frozen=True)
class FootTracks:
    """Where the feet and the body go, per frame of one placed motion.

    ``feet`` (T, 2, J, 3): each foot's J joints (the ends of its ``foot`` and ``toes``
    bones), left then right, y up; ``root`` (T, 3) the root's position; ``heading`` (T,)
    radians, the body's forward direction about the vertical (0 = +z).
    """

    feet: np.ndarray
    root: np.ndarray
    heading: np.ndarray

    def lowest(self) -> tuple[np.ndarray, np.ndarray]:
        """Each foot's lowest joint per frame: heights (T, 2) and that joint's horizontal step
        to the next frame (T - 1, 2, 2) as (x, z)."""
        heights = self.feet[:, :, :, 1]
        joint = heights.argmin(axis=2)  # (T, 2)
        frames = np.arange(self.feet.shape[0])[:, None]
        feet = np.arange(self.feet.shape[1])[None, :]
        lowest = heights[frames, feet, joint]
        here = self.feet[frames[:-1], feet, joint[:-1]]
        there = self.feet[frames[:-1] + 1, feet, joint[:-1]]
        return lowest, (there - here)[..., [0, 2]]


def foot_tracks(skeleton, channels, angles_tc: np.ndarray) -> FootTracks:
    """The :class:`FootTracks` of one motion (T, C) of a ``root: velocity`` model's channels
    (joint angles and :data:`tdbn.motion.root.ROOT_CHANNELS`), placed as every consumer
    places it (:func:`tdbn.motion.root.place_root`: the root integrated from its channels)."""
    from tdbn.motion.dataset import limb_side
    from tdbn.motion.kinematics import positions_from_angles
    from tdbn.motion.root import foot_joints, heading, place_root, split_root_channels

    if not split_root_channels(channels)[1]:
        raise ValueError("the foot measures need a motion with its root channels (root: velocity)")
    joint_channels, joint_angles, track = place_root(skeleton, channels, angles_tc)
    names, positions = positions_from_angles(skeleton, joint_channels, joint_angles, track)
    joints = foot_joints(skeleton)
    sides = [[j for j in joints if limb_side(names[j]) == side] for side in ("left", "right")]
    if not sides[0] or len(sides[0]) != len(sides[1]):
        raise ValueError(f"skeleton {skeleton.name!r}: no left and right foot joints alike "
                         f"({[names[j] for j in joints]})")
    return FootTracks(positions[:, sides], positions[:, 0], heading(skeleton, track))  # joint 0: the root


def _ground(heights_tf: np.ndarray, fps: float) -> np.ndarray:
    from scipy.ndimage import minimum_filter1d

    size = max(1, int(round(GROUND_WINDOW_S * fps))) | 1  # odd: centred on the frame
    return minimum_filter1d(heights_tf, size=size, axis=0, mode="nearest")


def foot_contact(tracks: FootTracks, fps: float, unit_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Contact per foot from frame t to t + 1: ``(contact (T - 1, 2) bool, speed (T - 1, 2))``,
    the speed being the horizontal speed (units/s) of the foot's lowest joint.

    A foot is in contact when (1) its lowest joint is within ``CONTACT_HEIGHT_M`` of the
    ground in both frames, as guided-motion-diffusion decides contact, and (2) it does
    not move forward, along the body's heading, faster than the root does. (1) alone
    holds for most of a swing in CMU's walks, whose toes clear the floor by 1-5 cm; a
    swinging foot overtakes the body, a planted or sliding one does not (a treadmill
    stride, whose planted foot slides back under a still body, stays in contact).

    Departure: the ground under a foot is its own lowest height within ``GROUND_WINDOW_S``
    around the frame, not the clip's lowest point (HumanML3D's floor), since the floor
    of CMU 02_01 rises 0.8 units (4.5 cm) over the clip's 2.9 s and the two feet's lowest
    joints stand at different heights.
    """
    heights, step = tracks.lowest()
    above = heights - _ground(heights, fps)
    low = CONTACT_HEIGHT_M / unit_m
    near = (above[:-1] < low) & (above[1:] < low)
    forward = np.stack([np.sin(tracks.heading[:-1]), np.cos(tracks.heading[:-1])], axis=1)  # (T-1, 2) as (x, z)
    foot_forward = np.einsum("tfc,tc->tf", step, forward)
    root_forward = np.einsum("tc,tc->t", np.diff(tracks.root[:, [0, 2]], axis=0), forward)
    contact = near & (foot_forward <= root_forward[:, None])
    return contact, np.hypot(step[..., 0], step[..., 1]) * fps


def foot_skating_share(tracks: FootTracks, fps: float, unit_m: float) -> float:
    """The share of frame steps in which a foot in :func:`foot_contact` skates.

    As guided-motion-diffusion's ``calculate_skating_ratio`` counts it: a foot skates
    when it is in contact and its horizontal speed exceeds ``SKATE_SPEED_M_S`` both in
    the step and on average over ``SKATE_WINDOW_S`` around it (a centred moving mean,
    zero outside the motion, as its ``uniform_filter1d(mode='constant')``); a step counts
    when either foot skates. Its thresholds are converted to the skeleton's units
    (``unit_m`` metres per unit) and its 5-frame window (at 20 fps) to the same 0.25 s at
    ``fps``; contact is :func:`foot_contact`'s, not height alone.
    """
    from scipy.ndimage import uniform_filter1d

    contact, speed = foot_contact(tracks, fps, unit_m)
    fast = SKATE_SPEED_M_S / unit_m
    size = max(1, int(round(SKATE_WINDOW_S * fps)))
    mean = uniform_filter1d(speed, size=size, axis=0, mode="constant")
    skating = contact & (speed > fast) & (mean > fast)
    return float(np.any(skating, axis=1).mean())


def foot_slide_speeds(tracks: FootTracks, fps: float, unit_m: float) -> np.ndarray:
    """(2,) per foot, left then right: the mean horizontal speed (units/s) of its lowest
    joint over the frame steps in :func:`foot_contact` (NaN for a foot never in contact)."""
    contact, speed = foot_contact(tracks, fps, unit_m)
    totals = np.where(contact, speed, 0.0).sum(axis=0)
    counts = contact.sum(axis=0)
    return np.where(counts > 0, totals / np.maximum(counts, 1), np.nan)


def foot_slide_speed_ratio(speeds: np.ndarray, reference_speeds: np.ndarray) -> float:
    """The worse foot's slide speed over the reference motion's (each foot over its own):
    ``max(speeds / reference_speeds)`` of two :func:`foot_slide_speeds`."""
    return float(np.max(np.asarray(speeds) / np.asarray(reference_speeds)))


# ----------------------------------------------------------------------------- the bottom RBM


def rbm_roundtrip(rbm, normalized_td: np.ndarray) -> np.ndarray:
    """(T, D) normalised frames encoded and decoded by a bottom RBM in mean field:
    ``v' = decode(p(h = 1 | v))``, the Gaussian mean given the hidden probabilities
    (``rbm`` has ``transform`` and ``decode``, as :class:`tdbn.models.trained.TrainedRBM`).
    What the bottom layer alone loses of the motion, before any dynamics."""
    return np.asarray(rbm.decode(rbm.transform(np.asarray(normalized_td, dtype=float))))


def foot_slide_under_noise(skeleton, channels, angles_tc: np.ndarray, columns, std_degrees: float, fps: float,
                           unit_m: float, rng: np.random.Generator,
                           clean_speeds: np.ndarray | None = None) -> tuple[float, float]:
    """A motion's feet with independent Gaussian noise of ``std_degrees`` on the angle
    ``columns`` of every frame (the root left as it is): the slide speed ratio of the worse
    foot over the clean motion's (:func:`foot_slide_speed_ratio`) and the skating share.

    The per-frame error of a model without a temporal term at the bottom (the RBM's round
    trip) is of this kind: the yardstick says how small such an error must be for a slide
    target. ``std_degrees = 0`` gives the clean motion: ratio 1. ``clean_speeds``: the clean
    motion's :func:`foot_slide_speeds`, when the caller has them (many draws of one motion).
    """
    angles_tc = np.asarray(angles_tc, dtype=float)
    if clean_speeds is None:
        clean_speeds = foot_slide_speeds(foot_tracks(skeleton, channels, angles_tc), fps, unit_m)
    noisy_tc = angles_tc.copy()
    columns = np.asarray(columns, dtype=int)
    noisy_tc[:, columns] += rng.normal(0.0, std_degrees, (len(angles_tc), len(columns))) if std_degrees > 0 else 0.0
    tracks = foot_tracks(skeleton, channels, noisy_tc)
    return (foot_slide_speed_ratio(foot_slide_speeds(tracks, fps, unit_m), clean_speeds),
            foot_skating_share(tracks, fps, unit_m))
