"""BVH reader/writer: exact values, every malformed-input error (with line numbers), real-file round trips."""

from __future__ import annotations

import pickle
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from reslgan.mocap import bvh
from reslgan.mocap.bvh import BVHError
from reslgan.mocap.motion import Motion
from reslgan.mocap.skeleton import Skeleton

# Line numbers:  1 HIERARCHY, 2 ROOT, 3 {, 4 OFFSET, 5 CHANNELS, 6 JOINT, 7 {, 8 OFFSET, 9 CHANNELS,
# 10 End Site, 11 {, 12 OFFSET, 13 }, 14 }, 15 }, 16 MOTION, 17 Frames, 18 Frame Time, 19-20 frames.
GOOD = """HIERARCHY
ROOT Hips
{
\tOFFSET 0.5 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 1 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 2 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 10 20 30 40 50 60
4 5 6 11 21 31 41 51 61
"""


def _lines(text: str = GOOD) -> list[str]:
    return text.split("\n")


def _replace_line(n: int, new: str | None, text: str = GOOD) -> str:
    """GOOD with 1-based line ``n`` replaced by ``new`` (or removed when None)."""
    lines = _lines(text)
    if new is None:
        del lines[n - 1]
    else:
        lines[n - 1] = new
    return "\n".join(lines)


def _write(tmp_path: Path, text: str | bytes, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    if isinstance(text, str):
        path.write_text(text, newline="")
    else:
        path.write_bytes(text)
    return path


def _expect(tmp_path: Path, text: str | bytes, line: int | None, phrase: str) -> BVHError:
    path = _write(tmp_path, text)
    with pytest.raises(BVHError) as info:
        bvh.read(path)
    err = info.value
    assert err.path == str(path)
    assert err.line == line, str(err)
    assert phrase.lower() in err.reason.lower(), str(err)
    prefix = f"{path}:{line}: " if line is not None else f"{path}: "
    assert str(err) == prefix + err.reason
    return err


# ------------------------------------------------------------------------------------------ good input


def test_good_values(tmp_path: Path) -> None:
    path = _write(tmp_path, GOOD)
    m = bvh.read(path)
    assert m.source == str(path)
    assert m.skeleton.names == ("Hips", "Spine")
    assert m.skeleton.parents.tolist() == [-1, 0]
    np.testing.assert_array_equal(m.skeleton.offsets, [[0.5, 0, 0], [0, 1, 0]])
    assert list(m.skeleton.end_sites) == [1]
    np.testing.assert_array_equal(m.skeleton.end_sites[1], [0, 2, 0])
    assert m.rotation_orders == ("ZYX", "ZXY")
    assert m.channels[0] == ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
    assert m.fps == 2.0 and m.meta["frame_time"] == 0.5
    np.testing.assert_array_equal(m.euler[:, 0], [[10, 20, 30], [11, 21, 31]])
    np.testing.assert_array_equal(m.euler[:, 1], [[40, 50, 60], [41, 51, 61]])
    np.testing.assert_array_equal(m.translations[:, 0], [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(m.translations[:, 1], [[0, 1, 0], [0, 1, 0]])


def test_messy_formatting_parses_like_clean(tmp_path: Path) -> None:
    clean = bvh.parse(GOOD)
    messy = (
        "\ufeff" + GOOD.replace("\t", "  \t ").replace("\n", "\r\n").replace("Frame Time: 0.5", "Frame Time:\t.5")
    ).replace("1 2 3 10", "1.0e0   2\t3e+00 1.0E1").replace("4 5 6", "\r\n\r\n  4 5 6").replace(" 61", " 6.1e1 ")
    messy = messy.replace("CHANNELS 3 Zrotation", "\r\n\r\nCHANNELS 3 Zrotation").replace("Frames: 2", "Frames:\t2  ")
    for data in (messy, messy.encode("utf-8")):
        m = bvh.parse(data)
        assert m.fps == clean.fps and m.skeleton.names == clean.skeleton.names
        np.testing.assert_array_equal(m.euler, clean.euler)
        np.testing.assert_array_equal(m.translations, clean.translations)
    m = bvh.read(_write(tmp_path, messy.encode("utf-8")))
    np.testing.assert_array_equal(m.euler, clean.euler)


def test_scientific_notation_negative_zero_and_short_frame_time() -> None:
    text = GOOD.replace("1 2 3 10 20 30", "5.1072e-06 -0 -0.000000 1E2 -2.5e+1 .25").replace(
        "Frame Time: 0.5", "Frame Time: .0083333"
    )
    m = bvh.parse(text)
    np.testing.assert_array_equal(m.translations[0, 0], [5.1072e-06, 0.0, 0.0])
    assert np.signbit(m.translations[0, 0, 1])
    np.testing.assert_array_equal(m.euler[0, 0], [100.0, -25.0, 0.25])
    assert m.fps == pytest.approx(1 / 0.0083333)


def test_partial_and_missing_channels() -> None:
    text = """HIERARCHY
ROOT R
{
OFFSET 1 2 3
CHANNELS 4 Yposition Xrotation Zrotation Yrotation
JOINT A
{
OFFSET 4 5 6
CHANNELS 0
JOINT B
{
OFFSET 7 8 9
CHANNELS 1 Zrotation
End Site
{
OFFSET 0 0 1
}
}
}
}
MOTION
Frames: 1
Frame Time: 0.01
-7 10 20 30 45
"""
    m = bvh.parse(text)
    assert m.rotation_orders == ("XZY", "ZYX", "ZXY")
    np.testing.assert_array_equal(m.translations[0], [[1, -7, 3], [4, 5, 6], [7, 8, 9]])
    np.testing.assert_array_equal(m.euler[0], [[10, 20, 30], [0, 0, 0], [45, 0, 0]])
    back = bvh.parse(bvh.dumps(m))
    assert back.channels == m.channels == (("Yposition", "Xrotation", "Zrotation", "Yrotation"), (), ("Zrotation",))
    np.testing.assert_allclose(back.euler, m.euler, atol=1e-6)
    np.testing.assert_allclose(back.translations, m.translations, atol=1e-6)


def test_zero_frames_and_blank_data_lines() -> None:
    empty = bvh.parse(GOOD.replace("Frames: 2", "Frames: 0").split("1 2 3")[0] + "\n\n")
    assert empty.n_frames == 0 and empty.euler.shape == (0, 2, 3)
    assert bvh.parse(bvh.dumps(empty)).n_frames == 0
    spaced = bvh.parse(GOOD.replace("\n4 5 6", "\n\n   \n4 5 6") + "\n\n  \n")
    np.testing.assert_array_equal(spaced.euler, bvh.parse(GOOD).euler)


def test_deep_hierarchy_is_not_recursive() -> None:
    depth = 10_000
    head = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 6 Xposition Yposition Zposition Zrotation "
            "Yrotation Xrotation"]  # fmt: skip
    for k in range(1, depth):
        head += [f"JOINT j{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Yrotation Xrotation"]
    head += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * depth
    row = " ".join(["1.5"] * (6 + 3 * (depth - 1)))
    text = "\n".join(head + ["MOTION", "Frames: 2", "Frame Time: 0.1", row, row, ""])
    m = bvh.parse(text)
    assert m.n_joints == depth and m.n_frames == 2
    assert m.skeleton.parents[-1] == depth - 2 and list(m.skeleton.end_sites) == [depth - 1]
    assert np.all(m.euler == 1.5)
    # The writer is iterative too: a 1,500-deep chain is past Python's default recursion limit.
    short = Motion(
        Skeleton(m.skeleton.names[:1500], m.skeleton.parents[:1500], m.skeleton.offsets[:1500], {1499: np.ones(3)}),
        m.channels[:1500], m.rotation_orders[:1500], m.euler[:, :1500], m.translations[:, :1500], m.fps,
    )  # fmt: skip
    back = bvh.parse(bvh.dumps(short))
    assert back.n_joints == 1500 and back.skeleton.parents.tolist() == list(range(-1, 1499))


def test_cached_header_gives_independent_skeletons() -> None:
    first = bvh.parse(GOOD)
    first.skeleton.offsets[1] = 99.0
    first.skeleton.end_sites[1][:] = 99.0
    second = bvh.parse(GOOD)
    np.testing.assert_array_equal(second.skeleton.offsets[1], [0, 1, 0])
    np.testing.assert_array_equal(second.skeleton.end_sites[1], [0, 2, 0])
    np.testing.assert_array_equal(second.translations[:, 1], [[0, 1, 0], [0, 1, 0]])


# ------------------------------------------------------------------------------------------ bad input

BAD_CASES = {
    # name: (text, line, phrase)
    "whitespace only": (" \n\t\r\n", None, "empty"),
    "no HIERARCHY": (_replace_line(1, None), 1, "no HIERARCHY"),
    "MOTION line missing": (_replace_line(16, None), 16, "expected MOTION"),
    "no MOTION section": ("\n".join(_lines()[:15]) + "\n", 16, "no MOTION"),
    "truncated mid-hierarchy": ("\n".join(_lines()[:9]), 9, "truncated hierarchy"),
    "missing closing brace": (_replace_line(15, None), 15, "unclosed"),
    "extra closing brace": (_replace_line(15, "}\n}"), 16, "unbalanced braces"),
    "truncated mid-frame": (GOOD.rstrip("\n")[:-9], 20, "too few values"),
    "row too long": (_replace_line(19, "1 2 3 10 20 30 40 50 60 70"), 19, "too many values (10, expected 9)"),
    "row too short": (_replace_line(19, "1 2 3 10 20 30 40 50"), 19, "too few values (8, expected 9)"),
    "long row then short row": (
        _replace_line(20, "4 5 6 11 21 31 41 51", _replace_line(19, "1 2 3 10 20 30 40 50 60 1")), 19, "too many",
    ),
    "row past 65535 tokens": (_replace_line(20, " ".join(["1"] * (65536 + 9))), 20, "too many values (65545"),
    "non-numeric value": (_replace_line(20, "4 5 6 11 21 abc 41 51 61"), 20, "non-numeric value 'abc' in column 6"),
    "glued numbers": (_replace_line(19, "1 2 3 10 20 30 40 50-60 70"), 19, "non-numeric value '50-60'"),
    "comma decimal": (_replace_line(19, "1 2 3 10 20 30 40 50 6,5"), 19, "non-numeric"),
    "NaN value": (_replace_line(20, "4 5 6 11 nan 31 41 51 61"), 20, "non-finite (NaN/Inf) value 'nan'"),
    "Inf value": (_replace_line(19, "1 2 3 -inf 20 30 40 50 60"), 19, "non-finite"),
    "overflowing value": (_replace_line(19, "1 2 3 1e999 20 30 40 50 60"), 19, "non-finite (overflowing)"),
    "Frames negative": (_replace_line(17, "Frames: -2"), 17, "negative"),
    "Frames missing": (_replace_line(17, None), 17, "missing 'Frames:'"),
    "Frames no value": (_replace_line(17, "Frames:"), 17, "Frames: has no value"),
    "Frames non-integer": (_replace_line(17, "Frames: 2.0"), 17, "not a non-negative integer"),
    "Frames absurd": (_replace_line(17, "Frames: 10000001"), 17, "absurd"),
    "Frames more than rows": (_replace_line(17, "Frames: 3"), 17, "Frames: 3 but only 2 data rows"),
    "Frames fewer than rows": (_replace_line(17, "Frames: 1"), 20, "more data rows (2) than Frames: 1"),
    "Frame Time zero": (_replace_line(18, "Frame Time: 0"), 18, "must be positive"),
    "Frame Time negative": (_replace_line(18, "Frame Time: -0.01"), 18, "must be positive"),
    "Frame Time non-numeric": (_replace_line(18, "Frame Time: fast"), 18, "not a number"),
    "Frame Time NaN": (_replace_line(18, "Frame Time: nan"), 18, "NaN"),
    "Frame Time absurd": (_replace_line(18, "Frame Time: 11"), 18, "absurd"),
    "Frame Time missing": (_replace_line(18, None), 18, "missing 'Frame Time:'"),
    "file ends after MOTION": ("\n".join(_lines()[:16]), 16, "missing 'Frames:'"),
    "unknown channel": (_replace_line(9, "CHANNELS 3 Zrotation Xrot Yrotation"), 9, "unknown channel name 'Xrot'"),
    "duplicate channel": (_replace_line(9, "CHANNELS 3 Zrotation Zrotation Yrotation"), 9, "listed twice"),
    "CHANNELS count too big": (_replace_line(5, "CHANNELS 7 Xposition Yposition Zposition Zrotation Yrotation "
                                                "Xrotation"), 5, "count 7 does not match the 6 names"),  # fmt: skip
    "CHANNELS count too small": (_replace_line(9, "CHANNELS 2 Zrotation Xrotation Yrotation"), 9, "does not match"),
    "CHANNELS count missing": (_replace_line(9, "CHANNELS Zrotation Xrotation Yrotation"), 9, "channel count"),
    "duplicate joint name": (_replace_line(6, "JOINT Hips"), 6, "duplicate joint name 'Hips'"),
    "OFFSET two values": (_replace_line(8, "OFFSET 0 1"), 8, "OFFSET needs 3 values, got 2"),
    "OFFSET four values": (_replace_line(8, "OFFSET 0 1 0 0"), 8, "OFFSET needs 3 values, got 4"),
    "OFFSET non-numeric": (_replace_line(8, "OFFSET 0 x 0"), 8, "non-numeric OFFSET value 'x'"),
    "OFFSET NaN": (_replace_line(12, "OFFSET 0 nan 0"), 12, "non-finite OFFSET"),
    "joint without OFFSET": (_replace_line(8, None), 6, "no OFFSET"),
    "JOINT outside ROOT": (_replace_line(2, "JOINT Hips"), 2, "JOINT outside ROOT"),
    "second ROOT": (GOOD.replace("MOTION", "ROOT Other\n{\nOFFSET 0 0 0\n}\nMOTION"), 16, "multiple ROOTs"),
    "missing brace after JOINT": (_replace_line(7, None), 7, "expected '{' after JOINT Spine"),
    "JOINT without name": (_replace_line(6, "JOINT"), 6, "without a name"),
    "End without Site": (_replace_line(10, "End"), 10, "followed by 'Site'"),
    "CHANNELS in End Site": (_replace_line(12, "OFFSET 0 2 0 CHANNELS 1 Xrotation"), 12, "End Site cannot"),
    "stray token": (_replace_line(8, "OFFSET 0 1 0 Foo"), 8, "OFFSET needs 3 values, got 4"),
}


@pytest.mark.parametrize("name", list(BAD_CASES))
def test_bad_input(tmp_path: Path, name: str) -> None:
    text, line, phrase = BAD_CASES[name]
    _expect(tmp_path, text, line, phrase)


def test_empty_file(tmp_path: Path) -> None:
    err = _expect(tmp_path, b"", None, "empty file")
    assert str(err).endswith(": empty file (no HIERARCHY, no MOTION)")
    _expect(tmp_path, b"\xef\xbb\xbf", None, "empty file")


def test_bad_input_with_crlf_keeps_line_numbers(tmp_path: Path) -> None:
    text, line, phrase = BAD_CASES["non-numeric value"]
    _expect(tmp_path, "\ufeff" + text.replace("\n", "\r\n"), line, phrase)
    text, line, phrase = BAD_CASES["OFFSET two values"]
    _expect(tmp_path, text.replace("\n", "\r\n"), line, phrase)


def test_error_format_and_pickling() -> None:
    err = BVHError("a/b.bvh", 12, "too few values")
    assert str(err) == "a/b.bvh:12: too few values" and isinstance(err, ValueError)
    assert str(BVHError("a/b.bvh", None, "empty file")) == "a/b.bvh: empty file"
    again = pickle.loads(pickle.dumps(err))
    assert (again.path, again.line, again.reason, str(again)) == (err.path, err.line, err.reason, str(err))
    with pytest.raises(BVHError, match=r"^<string>:20: frame 2"):
        bvh.parse(_replace_line(20, "1 2"))


# ------------------------------------------------------------------------------------------ writing


def _random_motion(frames: int = 50) -> Motion:
    rng = np.random.default_rng(0)
    m = bvh.parse(GOOD)
    euler = rng.uniform(-180, 180, (frames, 2, 3))
    translations = np.broadcast_to(m.skeleton.offsets, (frames, 2, 3)).copy()
    translations[:, 0] = rng.normal(0, 100, (frames, 3))
    return Motion(m.skeleton, m.channels, m.rotation_orders, euler, translations, 120.0, "rand")


def test_dumps_format_and_round_trip() -> None:
    m = _random_motion()
    text = bvh.dumps(m)
    lines = text.split("\n")
    assert lines[:6] == ["HIERARCHY", "ROOT Hips", "{", "\tOFFSET 0.500000 0.000000 0.000000",
                         "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation", "\tJOINT Spine"]
    assert "\t\tEnd Site" in lines and "\t\t\tOFFSET 0.000000 2.000000 0.000000" in lines
    assert "Frames: 50" in lines and "Frame Time: 0.008333333333" in lines
    back = bvh.parse(text)
    assert back.fps == pytest.approx(120.0, rel=1e-9)
    np.testing.assert_allclose(back.euler, m.euler, atol=5e-7)
    np.testing.assert_allclose(back.translations, m.translations, atol=5e-7)
    assert back.channels == m.channels and back.rotation_orders == m.rotation_orders


def test_dumps_rejects_non_finite() -> None:
    m = _random_motion(3)
    m.euler[1, 1, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite value at frame 1"):
        bvh.dumps(m)


@pytest.mark.parametrize("names", [("Hips", "Hips"), ("Hips", "Left\tArm"), ("Hips", "End Site"), ("Hips", "")])
def test_dumps_rejects_names_that_would_not_read_back(names: tuple[str, str]) -> None:
    m = _random_motion(2)
    skel = Skeleton(names, m.skeleton.parents, m.skeleton.offsets, m.skeleton.end_sites)
    bad = Motion(skel, m.channels, m.rotation_orders, m.euler, m.translations, m.fps)
    with pytest.raises(ValueError, match="cannot be written to BVH"):
        bvh.dumps(bad)


def test_write_is_atomic(tmp_path: Path) -> None:
    m = _random_motion(20)
    dest = tmp_path / "out.bvh"
    bvh.write(m, dest)
    assert dest.read_text() == bvh.dumps(m)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bvh"]
    np.testing.assert_allclose(bvh.read(dest).euler, m.euler, atol=5e-7)


def test_failed_write_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    big = _random_motion(3 * bvh._WRITE_CHUNK_ROWS)
    real = bvh._format_rows
    calls = []

    def flaky(rows: np.ndarray) -> str:
        calls.append(len(rows))
        if len(calls) == 2:  # the header and first chunk are already in the temp file
            raise RuntimeError("disk on fire")
        return real(rows)

    monkeypatch.setattr(bvh, "_format_rows", flaky)
    with pytest.raises(RuntimeError, match="disk on fire"):
        bvh.write(big, tmp_path / "new.bvh")
    assert len(calls) == 2
    assert list(tmp_path.iterdir()) == []
    # An existing file is left exactly as it was.
    old = tmp_path / "old.bvh"
    old.write_text("previous contents")
    calls.clear()
    with pytest.raises(RuntimeError):
        bvh.write(big, old)
    assert old.read_text() == "previous contents"
    assert [p.name for p in tmp_path.iterdir()] == ["old.bvh"]


def test_write_speed() -> None:
    rng = np.random.default_rng(1)
    names = tuple(f"j{k}" for k in range(31))
    skel = Skeleton(names, np.arange(-1, 30), rng.normal(size=(31, 3)), {30: np.zeros(3)})
    chans = (bvh.parse(GOOD).channels[0],) + (("Zrotation", "Yrotation", "Xrotation"),) * 30
    m = Motion(skel, chans, ("ZYX",) * 31, rng.uniform(-90, 90, (10_000, 31, 3)),
               rng.normal(size=(10_000, 31, 3)), 120.0)  # fmt: skip
    start = time.perf_counter()
    text = bvh.dumps(m)
    elapsed = time.perf_counter() - start
    assert text.count("\n") == 10_000 + text.split("MOTION")[0].count("\n") + 3
    assert elapsed < 2.0, f"dumps of 10k x 96 took {elapsed:.2f} s"


# ------------------------------------------------------------------------------------------ real files


@pytest.mark.shared
def test_every_shared_file_round_trips(shared_mocap: Path, shared_manifest: list[dict[str, str]]) -> None:
    assert len(shared_manifest) == 944
    for row in shared_manifest:
        path = shared_mocap / row["relpath"]
        m = bvh.read(path)
        where = row["relpath"]
        assert m.n_joints == int(row["joint_count"]), where
        assert m.n_frames == int(row["frames"]), where
        assert sum(len(c) for c in m.channels) == int(row["channels_total"]), where
        assert len(m.skeleton.end_sites) == int(row["end_sites"]), where
        assert m.meta["frame_time"] == float(row["frame_time"]), where
        assert Counter(m.rotation_orders).most_common(1)[0][0] == row["rotation_order"], where  # daz root: ZYX
        assert np.isfinite(m.euler).all() and np.isfinite(m.translations).all(), where
        back = bvh.parse(bvh.dumps(m), where)
        assert back.skeleton.names == m.skeleton.names and back.channels == m.channels, where
        assert np.array_equal(back.skeleton.parents, m.skeleton.parents), where
        assert back.fps == pytest.approx(m.fps, rel=1e-9), where
        assert np.abs(back.euler - m.euler).max(initial=0) <= 1e-4, where
        assert np.abs(back.translations - m.translations).max(initial=0) <= 1e-4, where
        assert back.skeleton.end_sites.keys() == m.skeleton.end_sites.keys(), where


@pytest.mark.shared
def test_real_file_crlf(shared_mocap: Path) -> None:
    raw = (shared_mocap / "cmu/mb2010/12_01.bvh").read_bytes()
    assert b"\r\n" in raw
    m = bvh.parse(raw)
    lf = bvh.parse(raw.replace(b"\r\n", b"\n"))
    np.testing.assert_array_equal(m.euler, lf.euler)
    assert m.skeleton.names[:3] == ("Hips", "LHipJoint", "LeftUpLeg")
