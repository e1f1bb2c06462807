"""Tests of tdbn.motion.acclaim (ASF/AMC reading and writing) and its CLI handlers.

Bad files are copies of the real CMU files with one line changed, so every error is
checked against the real layout: 02_01.amc has the header on lines 1-3, frame k's
number on line 4 + 30 (k - 1), then root and 28 bones (lowerback first).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdbn.motion import acclaim
from tdbn.motion.acclaim import AcclaimError, Motion, bend_window, bend_windows, read_amc, read_asf, values_from_angles, write_amc
from tdbn.cli.acclaim import add_positions, add_validate

REPO = Path(__file__).resolve().parents[1]

# From ../shared/data/cmu/README.md.
FRAME_COUNTS = {
    "02/02_01.amc": 343, "02/02_02.amc": 298, "02/02_03.amc": 173, "02/02_04.amc": 483,
    "02/02_05.amc": 1854, "02/02_06.amc": 2235, "02/02_07.amc": 2251, "02/02_08.amc": 1500,
    "02/02_09.amc": 1033, "02/02_10.amc": 2645, "03/03_01.amc": 432, "03/03_02.amc": 365,
}
PART_DOF = {
    "lfemur": 3, "ltibia": 1, "lfoot": 2, "ltoes": 1, "rfemur": 3, "rtibia": 1, "rfoot": 2, "rtoes": 1,
    "lclavicle": 2, "lhumerus": 3, "lradius": 1, "lwrist": 1, "lhand": 2, "lfingers": 1, "lthumb": 2,
    "rclavicle": 2, "rhumerus": 3, "rradius": 1, "rwrist": 1, "rhand": 2, "rfingers": 1, "rthumb": 2,
    "lowerback": 3, "upperback": 3, "thorax": 3, "lowerneck": 3, "upperneck": 3, "head": 3,
}


def frame_line(k: int) -> int:
    """1-based line of frame k's number in 02_01.amc."""
    return 4 + 30 * (k - 1)




def lines_of(path: Path) -> list[bytes]:
    """The file's lines, each with its own ending (CRLF in the real files)."""
    return path.read_bytes().splitlines(keepends=True)


def write_lines(path: Path, lines: list[bytes]) -> Path:
    path.write_bytes(b"".join(lines))
    return path


def replace_line(src: Path, dst: Path, number: int, text: str | None) -> Path:
    """Copy src to dst with 1-based line `number` replaced (None deletes it)."""
    lines = lines_of(src)
    assert 1 <= number <= len(lines)
    if text is None:
        del lines[number - 1]
    else:
        lines[number - 1] = text.encode() + b"\r\n"
    return write_lines(dst, lines)


def line_text(path: Path, number: int) -> str:
    return lines_of(path)[number - 1].decode().rstrip("\r\n")


def assert_error(excinfo, path: Path, line: int | None) -> AcclaimError:
    err = excinfo.value
    assert type(err) is AcclaimError
    assert err.path == str(path)
    assert err.line == line, str(err)
    assert str(err).startswith(f"{path}:{line}: expected " if line is not None else f"{path}: expected ")
    return err


# ----------------------------------------------------------------------------- ASF


def test_subject2_skeleton(skeleton, subject2_asf):
    assert skeleton.path == str(subject2_asf)
    assert skeleton.name == "VICON"
    assert skeleton.units == {"mass": 1.0, "length": 0.45, "angle": "deg"}
    assert skeleton.root_order == ("TX", "TY", "TZ", "RX", "RY", "RZ")
    assert skeleton.root_axis == "XYZ"
    np.testing.assert_array_equal(skeleton.root_position, [0, 0, 0])
    assert len(skeleton.bones) == 30
    assert sum(1 for b in skeleton.bones.values() if b.dof) == 28
    assert skeleton.dof_count == 62
    channels = skeleton.channels()
    assert len(channels) == 56 and channels[0] == "lfemur.rx"
    assert {name: b.n_dof for name, b in skeleton.bones.items() if b.dof} == PART_DOF
    assert list(skeleton.bones)[:3] == ["lhipjoint", "lfemur", "ltibia"]
    femur = skeleton.bones["lfemur"]
    assert femur.id == 2 and femur.length == 7.59371 and femur.axis_order == "XYZ"
    np.testing.assert_array_equal(femur.direction, [0.34202, -0.939693, 0])
    np.testing.assert_array_equal(femur.axis, [0, 0, 20])
    assert femur.dof == ("rx", "ry", "rz")
    assert femur.limits == ((-160.0, 20.0), (-70.0, 70.0), (-60.0, 70.0))
    assert skeleton.bones["lhipjoint"].dof == () and skeleton.bones["lhipjoint"].limits == ()
    assert skeleton.children["root"] == ["lhipjoint", "rhipjoint", "lowerback"]
    assert skeleton.children["thorax"] == ["lowerneck", "lclavicle", "rclavicle"]
    assert skeleton.parent["lthumb"] == "lwrist" and skeleton.children["ltoes"] == []
    order = skeleton.topological_order()
    assert sorted(order) == sorted(skeleton.bones)
    assert all(order.index(skeleton.parent[b]) < order.index(b) for b in order if skeleton.parent[b] != "root")


def test_subject3_skeleton(cmu_root):
    s3 = read_asf(cmu_root / "subjects" / "03" / "03.asf")
    assert len(s3.channels()) == 56 and s3.dof_count == 62


def test_asf_lf_and_crlf_same(subject2_asf, tmp_path, skeleton):
    lf = tmp_path / "lf.asf"
    lf.write_bytes(subject2_asf.read_bytes().replace(b"\r\n", b"\n"))
    other = read_asf(lf)
    assert other.channels() == skeleton.channels() and other.children == skeleton.children
    assert other.bones == skeleton.bones  # Bone compares field by field, arrays by value
    assert other.bones["lfemur"] != skeleton.bones["rfemur"] and len(set(other.bones.values())) == 30


def test_asf_radians_are_converted(subject2_asf, tmp_path):
    text = subject2_asf.read_bytes().decode()
    text = text.replace("angle deg", "angle rad").replace("axis 0 0 20  XYZ", f"axis 0 0 {math.pi / 2!r}  XYZ", 1)
    path = tmp_path / "rad.asf"
    path.write_text(text)
    s = read_asf(path)
    assert s.units["angle"] == "rad"
    np.testing.assert_allclose(s.bones["lfemur"].axis, [0, 0, 90])
    assert s.bones["lfemur"].limits[0] == pytest.approx((math.degrees(-160), math.degrees(20)))


def asf_line(path: Path, startswith: str, after: int = 0) -> int:
    for number, raw in enumerate(lines_of(path), start=1):
        if number > after and raw.decode().strip().startswith(startswith):
            return number
    raise AssertionError(startswith)


@pytest.mark.parametrize("section", [":root", ":bonedata", ":hierarchy"])
def test_asf_missing_section(subject2_asf, tmp_path, section):
    lines = lines_of(subject2_asf)
    start = asf_line(subject2_asf, section)
    # Drop the section's keyword and body up to the next keyword (or the end).
    stop = next((i for i in range(start, len(lines)) if lines[i].startswith(b":")), len(lines))
    path = write_lines(tmp_path / "bad.asf", lines[: start - 1] + lines[stop:])
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    err = assert_error(excinfo, path, None)
    assert section in err.expected


def test_asf_hierarchy_undefined_bone(subject2_asf, tmp_path):
    number = asf_line(subject2_asf, "lfemur ltibia")
    path = replace_line(subject2_asf, tmp_path / "bad.asf", number, "    lfemur ltibiaa")
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, number).found == "'ltibiaa'"


def test_asf_hierarchy_undefined_parent(subject2_asf, tmp_path):
    number = asf_line(subject2_asf, "lfemur ltibia")
    path = replace_line(subject2_asf, tmp_path / "bad.asf", number, "    lfemurr ltibia")
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, number)


def test_asf_unreachable_bone(subject2_asf, tmp_path):
    number = asf_line(subject2_asf, "lfoot ltoes")
    path = replace_line(subject2_asf, tmp_path / "bad.asf", number, None)
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    err = assert_error(excinfo, path, None)
    assert err.found == "ltoes without a parent"


def test_asf_cycle(subject2_asf, tmp_path):
    # ltoes becomes lfemur's parent instead of lhipjoint: lfemur -> ltibia -> lfoot -> ltoes -> lfemur.
    lines = lines_of(subject2_asf)
    hip = asf_line(subject2_asf, "lhipjoint lfemur")
    lines[hip - 1] = b"    ltoes lfemur\r\n"
    del lines[asf_line(subject2_asf, "lfoot ltoes") - 1]
    lines.insert(hip, b"    lfoot ltoes\r\n")
    path = write_lines(tmp_path / "bad.asf", lines)
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    err = assert_error(excinfo, path, None)
    assert "lfemur" in err.found and "cycle" in err.found


def test_asf_two_parents(subject2_asf, tmp_path):
    number = asf_line(subject2_asf, "rfemur rtibia")
    path = replace_line(subject2_asf, tmp_path / "bad.asf", number, "    rfemur rtibia ltibia")
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, number)


@pytest.mark.parametrize(
    ("startswith", "replacement"),
    [
        ("direction 0.34202 -0.939693 0", "direction 0.34202 -0.939693 x"),  # not a number
        ("direction 0.34202 -0.939693 0", "direction 0.34202 -0.939693"),  # too few
        ("direction 0.34202 -0.939693 0", "direction 0.34202 -0.939693 nan"),
        ("length 7.59371", "length 1e999"),  # overflows to inf
        ("axis 0 0 20  XYZ", "axis 0 0 20  XYW"),
        ("dof rx ry rz", "dof rx ry rw"),
        ("limits (-160.0 20.0)", "limits (-160.0 20.0"),
        ("id 2", "id two"),
        ("name lfemur", "name lhipjoint"),  # duplicate bone name
        ("begin", "bgin"),
        ("order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RY"),
        ("mass 1.0", "mass -1"),
    ],
)
def test_asf_bad_line(subject2_asf, tmp_path, startswith, replacement):
    number = asf_line(subject2_asf, startswith)
    path = replace_line(subject2_asf, tmp_path / "bad.asf", number, replacement)
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    err = excinfo.value
    assert type(err) is AcclaimError and err.path == str(path)
    # A duplicate name is reported at the name line of the second bone; all others on the line itself.
    assert err.line == number


def test_asf_limits_count(subject2_asf, tmp_path):
    # ltibia has one dof; give it a second limit line.
    number = asf_line(subject2_asf, "limits (-10.0 170.0)")
    lines = lines_of(subject2_asf)
    lines.insert(number, b"           (-1.0 1.0)\r\n")
    path = write_lines(tmp_path / "bad.asf", lines)
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, number + 2)  # reported at the bone's "end"


def test_asf_non_ascii_and_missing_end(subject2_asf, tmp_path):
    number = asf_line(subject2_asf, "name lfemur")
    lines = lines_of(subject2_asf)
    lines[number - 1] = "     name lfémur\r\n".encode("utf-8")
    path = write_lines(tmp_path / "bad.asf", lines)
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, number)
    lines = lines_of(subject2_asf)
    hierarchy = asf_line(subject2_asf, ":hierarchy")
    path = write_lines(tmp_path / "noend.asf", lines[: hierarchy - 3])  # cut inside the last bone
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, None)


def test_missing_file(tmp_path):
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(tmp_path / "nope.asf")
    assert excinfo.value.line is None


def test_error_format():
    err = AcclaimError("a.amc", 12, "a number", "'x'")
    assert str(err) == "a.amc:12: expected a number, found 'x'"
    assert str(AcclaimError("a.asf", None, "a :root section", "none")) == "a.asf: expected a :root section, found none"
    assert isinstance(err, ValueError)
    assert (err.path, err.line, err.expected, err.found) == ("a.amc", 12, "a number", "'x'")


# ----------------------------------------------------------------------------- AMC


def test_walk_motion(walk, skeleton, walk_amc):
    assert walk.n_frames == 343 and walk.angle_unit == "deg" and walk.path == str(walk_amc)
    np.testing.assert_array_equal(walk.frame_numbers, np.arange(1, 344))
    assert walk.values["root"].shape == (343, 6)
    np.testing.assert_array_equal(walk.values["root"][0], [10.4194, 16.7048, -30.1003, -2.48972, -9.82194, -3.00914])
    assert walk.values["ltoes"][-1, 0] == -24.1466
    assert walk.values["lhipjoint"].shape == (343, 0)
    angles = walk.angles(skeleton.channels())
    assert angles.shape == (343, 56)
    assert angles[0, 0] == -28.0191  # lfemur.rx of frame 1
    np.testing.assert_array_equal(walk.angles(["lhand.rz", "root.TY"]), np.c_[walk.values["lhand"][:, 1], walk.root[:, 1]])
    with pytest.raises(KeyError):
        walk.angles(["lfemur.rw"])


def test_every_shared_amc_reads(cmu_root):
    skeletons = {s: read_asf(cmu_root / "subjects" / s / f"{s}.asf") for s in ("02", "03")}
    for name, frames in FRAME_COUNTS.items():
        motion = read_amc(cmu_root / "subjects" / name, skeletons[name[:2]])
        assert motion.n_frames == frames, name
        assert all(np.isfinite(v).all() for v in motion.values.values())


def test_amc_lf_same_as_crlf(walk_amc, skeleton, walk, tmp_path):
    lf = tmp_path / "lf.amc"
    lf.write_bytes(walk_amc.read_bytes().replace(b"\r\n", b"\n"))
    other = read_amc(lf, skeleton)
    for name in walk.values:
        np.testing.assert_array_equal(other.values[name], walk.values[name])


def test_amc_shuffled_bones_within_frames(walk_amc, skeleton, walk, tmp_path):
    lines = lines_of(walk_amc)
    rng = random.Random(1)
    out = lines[:3]
    for k in range(1, 344):
        start = frame_line(k) - 1
        body = lines[start + 1 : start + 30]
        rng.shuffle(body)
        out += [lines[start], *body]
    path = write_lines(tmp_path / "shuffled.amc", out)
    other = read_amc(path, skeleton)
    for name in walk.values:
        np.testing.assert_array_equal(other.values[name], walk.values[name])


def test_amc_radians_keyword(walk_amc, skeleton, tmp_path):
    path = replace_line(walk_amc, tmp_path / "rad.amc", 3, ":RADIANS")
    assert read_amc(path, skeleton).angle_unit == "rad"


def test_amc_round_trip(walk, skeleton, tmp_path, subject2_asf):
    out = write_amc(tmp_path / "sub" / "walk.amc", walk, skeleton)
    text = out.read_text()
    assert text.startswith(f"#!OML:ASF {subject2_asf}\n:FULLY-SPECIFIED\n:DEGREES\n1\nroot ")
    again = read_amc(out, skeleton)
    np.testing.assert_array_equal(again.frame_numbers, np.arange(1, 344))
    assert set(again.values) == set(walk.values)
    for name in walk.values:
        np.testing.assert_array_equal(again.values[name], walk.values[name])
    assert not [p for p in out.parent.iterdir() if p.name != "walk.amc"]  # no temp file left


def test_amc_round_trip_exact_for_arbitrary_floats(skeleton, tmp_path):
    rng = np.random.default_rng(0)
    angles = rng.normal(scale=50.0, size=(7, 56)) * 10.0 ** rng.integers(-20, 5, size=(7, 56))
    root = rng.normal(size=(7, 6))
    values = values_from_angles(skeleton, skeleton.channels(), angles, root)
    path = write_amc(tmp_path / "x.amc", values, skeleton, asf_path="x.asf")
    again = read_amc(path, skeleton)
    np.testing.assert_array_equal(again.angles(), angles)
    np.testing.assert_array_equal(again.root, root)


def test_write_amc_radians_motion_converted(walk_amc, skeleton, tmp_path):
    motion = read_amc(walk_amc, skeleton)
    rad = Motion(motion.path, "rad", motion.frame_numbers,
                 {k: v.copy() for k, v in motion.values.items()}, skeleton)
    for name, v in rad.values.items():
        if name == "root":
            v[:, 3:] = np.radians(v[:, 3:])
        else:
            v[:] = np.radians(v)
    again = read_amc(write_amc(tmp_path / "deg.amc", rad, skeleton), skeleton)
    np.testing.assert_allclose(again.angles(), motion.angles(), atol=1e-9)
    np.testing.assert_array_equal(again.root[:, :3], motion.root[:, :3])


def test_write_amc_rejects_bad_values(skeleton, tmp_path):
    with pytest.raises(ValueError):
        write_amc(tmp_path / "x.amc", {"root": np.zeros((3, 5))}, skeleton)
    with pytest.raises(ValueError):
        write_amc(tmp_path / "x.amc", {"root": np.full((3, 6), np.nan)}, skeleton)
    assert not list(tmp_path.iterdir())


# One line changed in a copy of 02_01.amc: (line, new text or None to delete, expected error line).
BAD_AMC = {
    "unknown_bone": (6, "lowerbak 7.86573 1.57272 6.3571", 6),
    "too_few_values": (6, "lowerback 7.86573 1.57272", 6),
    "too_many_values": (5, "root 10.4194 16.7048 -30.1003 -2.48972 -9.82194 -3.00914 1", 5),
    "not_a_number": (6, "lowerback 7.86573 abc 6.3571", 6),
    "nan": (6, "lowerback 7.86573 nan 6.3571", 6),
    "inf": (6, "lowerback 7.86573 -inf 6.3571", 6),
    "overflow": (6, "lowerback 7.86573 1e400 6.3571", 6),
    "underscore": (6, "lowerback 7.86573 1_5 6.3571", 6),
    "frame_skipped": (frame_line(2), "3", frame_line(2)),
    "frame_repeated": (frame_line(3), "2", frame_line(3)),
    "duplicate_bone": (7, "lowerback 7.86573 1.57272 6.3571", 7),
    "data_before_first_frame": (4, None, 4),
    "missing_bone_mid_file": (frame_line(5) + 3, None, frame_line(6) - 1),
    "unknown_keyword": (2, ":FULLY-SPECIFIED-ISH", 2),
    "keyword_after_frames": (frame_line(2), ":DEGREES", frame_line(2)),
    "non_ascii": (6, "lowerback 7.86573 1.5\u00b2 6.3571", 6),
}


@pytest.mark.parametrize("case", sorted(BAD_AMC))
def test_amc_error(case, walk_amc, skeleton, tmp_path):
    number, text, expected_line = BAD_AMC[case]
    path = replace_line(walk_amc, tmp_path / f"{case}.amc", number, text)
    with pytest.raises(AcclaimError) as excinfo:
        read_amc(path, skeleton)
    assert_error(excinfo, path, expected_line)


def test_amc_truncated(walk_amc, skeleton, tmp_path):
    lines = lines_of(walk_amc)
    path = write_lines(tmp_path / "cut.amc", lines[:-5])
    with pytest.raises(AcclaimError) as excinfo:
        read_amc(path, skeleton)
    err = assert_error(excinfo, path, len(lines) - 5)
    assert "frame 343" in err.expected and err.found == "end of file"
    # Cut in the middle of a line ("lfoot -13.6748 -0.618019"): too few values there.
    path = write_lines(tmp_path / "cut2.amc", lines[:-2] + [lines[-2][:12]])
    with pytest.raises(AcclaimError) as excinfo:
        read_amc(path, skeleton)
    assert_error(excinfo, path, len(lines) - 1)


def test_amc_no_frames(walk_amc, skeleton, tmp_path):
    path = write_lines(tmp_path / "empty.amc", lines_of(walk_amc)[:3])
    with pytest.raises(AcclaimError) as excinfo:
        read_amc(path, skeleton)
    assert_error(excinfo, path, None)
    (tmp_path / "void.amc").write_bytes(b"")
    with pytest.raises(AcclaimError):
        read_amc(tmp_path / "void.amc", skeleton)


def test_bend_window_02_06(cmu_root, skeleton):
    motion = read_amc(cmu_root / "subjects" / "02" / "02_06.amc", skeleton)
    assert bend_window(motion) == (68, 145, 239)
    assert bend_window(motion, skeleton) == (68, 145, 239)
    with pytest.raises(ValueError):
        bend_window(motion, drop=100.0)
    windows = bend_windows(motion)
    assert [(start, stop) for start, _, stop in windows] == [
        (68, 239), (378, 578), (712, 905), (1042, 1227), (1375, 1562), (1697, 1882)]
    assert windows[0] == (68, 145, 239)
    height = motion.values["root"][:, skeleton.root_order.index("TY")]
    assert all(start < lowest < stop and height[lowest] == height[start:stop].min() for start, lowest, stop in windows)
    assert bend_windows(motion, drop=100.0) == []


def test_bend_window_command_lists_every_bend(cmu_root, capsys):
    from tdbn.cli import main

    folder = cmu_root / "subjects" / "02"
    assert main(["bend-window", str(folder / "02.asf"), str(folder / "02_06.amc")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{folder / '02_06.amc'}: standing pelvis height 17.74")
    assert len(lines) == 7 and lines[1].split()[:6] == ["bend", "1:", "frames", "68-239", "lowest", "145"]
    assert main(["bend-window", str(folder / "02.asf"), str(folder / "02_01.amc")]) == 1


# ----------------------------------------------------------------------------- CLI


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tdbn")
    sub = parser.add_subparsers(dest="command", required=True)
    add_validate(sub)
    add_positions(sub)
    return parser


def _have_cli() -> bool:
    """Whether tdbn.cli exists and registers validate (the lead's module)."""
    try:
        from tdbn import cli  # noqa: F401
    except ImportError:
        return False
    return "validate" in (Path(cli.__file__).read_text())


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """Run ``tdbn <argv>`` in-process (the real tdbn.cli.main when present)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        if _have_cli():
            from tdbn.cli import main

            try:
                status = main(argv)
            except SystemExit as exc:  # argparse errors
                status = exc.code
        else:
            args = _parser().parse_args(argv)
            status = args.func(args)
    return status, out.getvalue(), err.getvalue()


def test_validate_every_shared_file(cmu_root):
    for subject in ("02", "03"):
        amcs = [cmu_root / "subjects" / n for n in FRAME_COUNTS if n.startswith(subject)]
        status, out, err = run_cli(["validate", str(cmu_root / "subjects" / subject / f"{subject}.asf"), *map(str, amcs)])
        assert status == 0 and err == ""
        assert "30 bones (28 with dof), 62 dof" in out
        for amc in amcs:
            frames = FRAME_COUNTS[f"{subject}/{amc.name}"]
            assert f"{amc}: AMC: {frames} frames (1-{frames}), {frames / 120:.2f} s at 120 fps" in out


def test_validate_fps_option(subject2_asf, walk_amc):
    status, out, _ = run_cli(["validate", str(subject2_asf), str(walk_amc), "--fps", "40"])
    assert status == 0 and f"{343 / 40:.2f} s at 40 fps" in out
    # the real walk: the feet leave the ground and the root travels about 60 units
    assert "lowest foot height -0.0544 to 1.2528" in out and "root path 59.7 units" in out


def test_validate_reports_bad_line(subject2_asf, walk_amc, tmp_path):
    bad = replace_line(walk_amc, tmp_path / "02_01.amc", 100, "rhand 1.0 oops")
    status, out, err = run_cli(["validate", str(subject2_asf), str(walk_amc), str(bad)])
    assert status == 1
    assert err.startswith(f"error: {bad}:100: expected ") and "Traceback" not in err
    assert f"{walk_amc}: AMC: 343 frames" in out  # the good file is still summarised


def test_validate_bad_asf(subject2_asf, walk_amc, tmp_path):
    bad = replace_line(subject2_asf, tmp_path / "02.asf", 2, ":bogus")
    status, _, err = run_cli(["validate", str(bad), str(walk_amc)])
    assert status == 1 and err.startswith(f"error: {bad}:2: expected ")


def test_validate_subprocess_no_traceback(subject2_asf, walk_amc, tmp_path):
    bad = replace_line(walk_amc, tmp_path / "02_01.amc", frame_line(7), "8")
    env = dict(os.environ, PYTHONPATH=str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    if _have_cli():
        cmd = [sys.executable, "-m", "tdbn", "validate", str(subject2_asf), str(bad)]
    else:  # before tdbn.cli exists: the same handler through a stand-in parser
        code = (
            "import argparse,sys;from tdbn.cli.acclaim import add_validate;"
            "p=argparse.ArgumentParser();s=p.add_subparsers();add_validate(s);"
            "a=p.parse_args(sys.argv[1:]);sys.exit(a.func(a))"
        )
        cmd = [sys.executable, "-c", code, "validate", str(subject2_asf), str(bad)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip() == f"error: {bad}:{frame_line(7)}: expected frame number 7, found 8"


def test_positions_command(subject2_asf, walk_amc, tmp_path, skeleton, walk):
    h5py = pytest.importorskip("h5py")
    from tdbn.motion.kinematics import forward_kinematics

    out = tmp_path / "out" / "positions.h5"
    status, _, err = run_cli(["positions", str(subject2_asf), str(walk_amc), "-o", str(out)])
    assert status == 0, err
    names, expected = forward_kinematics(skeleton, walk)
    with h5py.File(out, "r") as h5:
        assert h5.attrs["stage"] == "positions"
        assert h5.attrs["source_asf"] == str(subject2_asf) and h5.attrs["source_amc"] == str(walk_amc)
        assert h5["positions"].dtype == np.float64 and h5["positions"].shape == (343, 31, 3)
        np.testing.assert_array_equal(h5["positions"][()], expected)
        assert [j.decode() for j in h5["joints"][()]] == names
        assert h5py.check_string_dtype(h5["joints"].dtype).encoding == "utf-8"
    assert [p.name for p in out.parent.iterdir()] == ["positions.h5"]


def test_positions_command_bad_input(subject2_asf, walk_amc, tmp_path):
    bad = replace_line(walk_amc, tmp_path / "bad.amc", 5, "root 1 2 3")
    out = tmp_path / "positions.h5"
    status, _, err = run_cli(["positions", str(subject2_asf), str(bad), "-o", str(out)])
    assert status == 1 and err.startswith(f"error: {bad}:5: ") and not out.exists()


def test_module_exports():
    for name in acclaim.__all__:
        assert hasattr(acclaim, name)


def test_amc_dofless_bone_line_allowed(walk_amc, skeleton, walk, tmp_path):
    # A bone without dof may be listed with no values (some exporters do); it changes nothing.
    lines = lines_of(walk_amc)
    lines.insert(4, b"lhipjoint\r\n")
    other = read_amc(write_lines(tmp_path / "hip.amc", lines), skeleton)
    np.testing.assert_array_equal(other.angles(), walk.angles())
    lines[4] = b"lhipjoint 1.0\r\n"
    with pytest.raises(AcclaimError) as excinfo:
        read_amc(write_lines(tmp_path / "hip1.amc", lines), skeleton)
    assert_error(excinfo, tmp_path / "hip1.amc", 5)


def test_asf_root_defaults_and_order_required(subject2_asf, tmp_path):
    lines = lines_of(subject2_asf)
    keep = [ln for ln in lines if not ln.strip().startswith((b"position", b"orientation", b"axis XYZ"))]
    s = read_asf(write_lines(tmp_path / "defaults.asf", keep))
    assert s.root_axis == "XYZ" and not s.root_position.any() and not s.root_orientation.any()
    number = asf_line(subject2_asf, "order TX")
    path = replace_line(subject2_asf, tmp_path / "noorder.asf", number, None)
    with pytest.raises(AcclaimError) as excinfo:
        read_asf(path)
    assert_error(excinfo, path, asf_line(subject2_asf, ":root"))
