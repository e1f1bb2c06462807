"""Fuzzing the ASF/AMC readers with mutated copies of the real CMU files.

Each example takes a real file (02.asf, or the first 30 frames of 02_01.amc so that an
example parses in a millisecond or two), applies a few random mutations (lines deleted,
duplicated, cut, swapped, numbers corrupted, tokens replaced, random bytes inserted)
and reads it. The readers may succeed or raise :class:`AcclaimError`, whose ``path`` is
the file and whose ``line`` is None or a line of the file; no other exception may escape.

The CI budget is 300 examples per test, derandomised so that runs are reproducible.
For a long run::

    TDBN_FUZZ_EXAMPLES=20000 pytest tests/test_fuzz_acclaim.py
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tdbn.motion.acclaim import AcclaimError, read_amc, read_asf
from tdbn.motion.kinematics import forward_kinematics

EXAMPLES = int(os.environ.get("TDBN_FUZZ_EXAMPLES", "300"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,  # CI reproducible; a long run explores the same way but further
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large],
)

NASTY_TOKENS = [
    "nan", "inf", "-inf", "1e999", "-1e-999", "1_0", "0x10", "", "begin", "end", ":root", ":bonedata",
    ":hierarchy", ":DEGREES", ":RADIANS", "root", "lfemur", "(", ")", "(-1 1)", "#", "\t", "-", ".", "e5",
    "99999999999999999999999", "\u00e9", "\x00", "1" * 5000, "limits", "dof", "rx", "XYZ",
]


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="tdbn-fuzz-") as d:
        yield Path(d)


@pytest.fixture(scope="module")
def asf_lines(subject2_asf) -> list[bytes]:
    return subject2_asf.read_bytes().splitlines(keepends=True)


@pytest.fixture(scope="module")
def amc_lines(walk_amc) -> list[bytes]:
    # Header (3 lines) and the first 30 frames of 30 lines each.
    return walk_amc.read_bytes().splitlines(keepends=True)[: 3 + 30 * 30]


@st.composite
def mutations(draw, n_lines: int):
    """A list of (kind, line index, argument) edits."""
    kinds = st.sampled_from(["delete", "duplicate", "cut", "swap", "number", "token", "bytes", "crlf", "join"])
    edits = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(kinds)
        index = draw(st.integers(0, n_lines - 1))
        if kind in ("cut", "swap", "join"):
            arg = draw(st.integers(0, n_lines + 80))
        elif kind == "number":
            arg = draw(st.one_of(
                st.floats(allow_nan=True, allow_infinity=True).map(repr),
                st.integers(-10**30, 10**30).map(str),
                st.sampled_from(NASTY_TOKENS),
            ))
        elif kind == "token":
            arg = draw(st.one_of(st.sampled_from(NASTY_TOKENS), st.text(max_size=8)))
        elif kind == "bytes":
            arg = draw(st.binary(min_size=1, max_size=12))
        else:
            arg = None
        edits.append((kind, index, arg, draw(st.integers(0, 50))))
    return edits


def apply(lines: list[bytes], edits) -> bytes:
    lines = list(lines)
    for kind, index, arg, pick in edits:
        if not lines:
            break
        index %= len(lines)
        line = lines[index]
        if kind == "delete":
            del lines[index]
        elif kind == "duplicate":
            lines.insert(index, line)
        elif kind == "cut":  # truncate the line at a byte, or the file at that line
            if pick % 2:
                lines[index] = line[: arg % (len(line) + 1)]
            else:
                lines = lines[:index]
        elif kind == "swap":
            other = arg % len(lines)
            lines[index], lines[other] = lines[other], lines[index]
        elif kind in ("number", "token"):
            tokens = line.split()
            if tokens:
                tokens[pick % len(tokens)] = arg.encode("utf-8", "surrogatepass")
            lines[index] = b" ".join(tokens) + b"\r\n"
        elif kind == "bytes":
            at = pick % (len(line) + 1)
            lines[index] = line[:at] + arg + line[at:]
        elif kind == "crlf":
            lines[index] = line.replace(b"\r\n", b"\n") if pick % 2 else line.replace(b"\r\n", b"\r")
        elif kind == "join":
            lines[index] = line.rstrip(b"\r\n") + b" "
    return b"".join(lines)


def check_error(err: AcclaimError, path: Path, data: bytes) -> None:
    assert type(err) is AcclaimError
    assert err.path == str(path)
    n_lines = data.count(b"\n") + 1
    assert err.line is None or 1 <= err.line <= n_lines, (err.line, n_lines)
    assert str(err).startswith(str(path))
    assert isinstance(err.expected, str) and err.expected


@FUZZ
@given(data=st.data())
def test_fuzz_asf(data, asf_lines, workdir, amc_lines):
    blob = apply(asf_lines, data.draw(mutations(len(asf_lines))))
    path = workdir / "fuzz.asf"
    path.write_bytes(blob)
    try:
        skeleton = read_asf(path)
    except AcclaimError as err:
        check_error(err, path, blob)
        return
    # A skeleton that parses is consistent, and reading motion with it fails cleanly too.
    assert set(skeleton.parent) == set(skeleton.bones)
    assert sorted(skeleton.topological_order()) == sorted(skeleton.bones)
    for bone in skeleton.bones.values():
        assert len(bone.limits) == len(bone.dof)
        assert np.isfinite(bone.direction).all() and np.isfinite(bone.axis).all()
    amc = workdir / "fuzz_for_asf.amc"
    amc.write_bytes(b"".join(amc_lines[:63]))  # two frames
    try:
        motion = read_amc(amc, skeleton)
    except AcclaimError as err:
        check_error(err, amc, amc.read_bytes())
        return
    _, positions = forward_kinematics(skeleton, motion)
    assert np.isfinite(positions).all()


@FUZZ
@given(data=st.data())
def test_fuzz_amc(data, amc_lines, skeleton, workdir):
    blob = apply(amc_lines, data.draw(mutations(len(amc_lines))))
    path = workdir / "fuzz.amc"
    path.write_bytes(blob)
    try:
        motion = read_amc(path, skeleton)
    except AcclaimError as err:
        check_error(err, path, blob)
        return
    assert motion.n_frames >= 1
    assert np.array_equal(motion.frame_numbers, motion.frame_numbers[0] + np.arange(motion.n_frames))
    for name in skeleton.moving_bones():
        values = motion.values[name]
        assert values.shape == (motion.n_frames, skeleton.n_dof(name))
        assert np.isfinite(values).all()


@FUZZ
@given(blob=st.binary(max_size=2000))
def test_fuzz_random_bytes(blob, skeleton, workdir):
    for suffix, reader in ((".asf", lambda p: read_asf(p)), (".amc", lambda p: read_amc(p, skeleton))):
        path = workdir / f"random{suffix}"
        path.write_bytes(blob)
        try:
            reader(path)
        except AcclaimError as err:
            check_error(err, path, blob)
