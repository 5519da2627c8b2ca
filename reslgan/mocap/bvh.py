"""BVH reading and writing, vectorised, with errors that name the file and line.

The hierarchy is parsed iteratively (so arbitrarily deep skeletons cannot hit Python's recursion
limit) and cached by its exact bytes (a data set's files share a few headers). The motion block,
nearly all of a file's bytes, is parsed in one call to numpy's C text reader, which also checks that
every row has the same number of values; only when something is wrong is the block re-read row by
row, to say exactly which line is bad and why.
Nothing is dropped or corrected: every frame, channel and End Site in the file ends up in the
:class:`~reslgan.mocap.motion.Motion`, and :func:`dumps` writes them back.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

from reslgan.common.atomic import atomic_output
from reslgan.mocap.motion import Motion
from reslgan.mocap.skeleton import Skeleton

#: Limits beyond which a header value is taken as corrupt rather than as a real clip.
MAX_FRAMES = 10_000_000
MAX_FRAME_TIME_S = 10.0

_BOM = b"\xef\xbb\xbf"
_AXES = "XYZ"
# lower-case channel name -> (canonical name, kind "position"/"rotation", axis 0..2)
_CHANNELS = {
    f"{a.lower()}{kind}": (f"{a}{kind}", kind, i) for kind in ("position", "rotation") for i, a in enumerate(_AXES)
}
_KEYWORDS = frozenset({"HIERARCHY", "ROOT", "JOINT", "End", "OFFSET", "CHANNELS", "{", "}", "MOTION"})
_MOTION_LINE = re.compile(rb"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)
_FRAMES_LINE = re.compile(r"^Frames\s*:\s*(.*)$")
_FRAME_TIME_LINE = re.compile(r"^Frame\s+Time\s*:\s*(.*)$")
_FLOAT_TEXT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_WRITE_CHUNK_ROWS = 2048


class BVHError(ValueError):
    """A malformed BVH file; ``str(e)`` is ``"PATH:LINE: reason"`` (or ``"PATH: reason"``)."""

    def __init__(self, path: str, line: int | None, reason: str) -> None:
        self.path = str(path)
        self.line = line
        self.reason = reason
        super().__init__(str(self))

    def __str__(self) -> str:
        if self.line is None:
            return f"{self.path}: {self.reason}"
        return f"{self.path}:{self.line}: {self.reason}"

    def __reduce__(self):  # keep path/line/reason across pickling (multiprocessing, snakemake)
        return (type(self), (self.path, self.line, self.reason))


# --------------------------------------------------------------------------------------------- reading


def read(path: str | os.PathLike) -> Motion:
    """Read a BVH file (bytes, so any line ending or BOM is fine); fps is 1 / Frame Time."""
    return parse(Path(path).read_bytes(), str(path))


def parse(text: str | bytes, path: str = "<string>") -> Motion:
    """Parse BVH text; ``path`` is only used in error messages and as ``Motion.source``."""
    data = text.encode("utf-8") if isinstance(text, str) else text if isinstance(text, bytes) else bytes(text)
    if data.startswith(_BOM):
        data = data[len(_BOM) :]
    if not data or data.isspace():
        raise BVHError(path, None, "empty file (no HIERARCHY, no MOTION)")
    motion = _find_motion(data)
    if motion is None:
        _parse_hierarchy(_decode(data), path, found_motion=False)  # raises first if the hierarchy is bad
        raise BVHError(path, _line_of(data, len(data)), "no MOTION section after the hierarchy")
    skel, channels, orders = _hierarchy(data[: motion[0]], path)

    motion_line = _line_of(data, motion[0])
    pos = _next_line(data, motion[1])
    frames_text, frames_line, pos = _header_value(data, pos, motion_line, _FRAMES_LINE, "Frames:", path)
    n_frames = _parse_frames_count(frames_text, frames_line, path)
    ft_text, ft_line, pos = _header_value(data, pos, frames_line, _FRAME_TIME_LINE, "Frame Time:", path)
    frame_time = _parse_frame_time(ft_text, ft_line, path)

    n_channels = sum(len(c) for c in channels)
    values = _parse_frames(data, pos, ft_line + 1, n_channels, n_frames, frames_line, path)

    euler, translations = _scatter(values, skel, channels, orders)
    return Motion(
        skel, channels, orders, euler, translations, 1.0 / frame_time, str(path),
        {"frame_time": frame_time, "frames": n_frames},
    )  # fmt: skip


def _find_motion(data: bytes) -> tuple[int, int] | None:
    """(start, end) of the first line that is just ``MOTION``, or None."""
    i = data.find(b"MOTION")
    if i >= 0:  # fast path: the first occurrence is the keyword line
        start = data.rfind(b"\n", 0, i) + 1
        end = data.find(b"\n", i)
        end = len(data) if end < 0 else end
        if data[start:end].strip(b" \t\r") == b"MOTION":
            return start, end
    m = _MOTION_LINE.search(data)
    return None if m is None else (m.start(), m.end())


#: Parsed hierarchies by exact header bytes: a data set's files mostly share a few headers.
_HIERARCHY_CACHE: dict[bytes, tuple[Skeleton, tuple[tuple[str, ...], ...], tuple[str, ...]]] = {}
_HIERARCHY_CACHE_SIZE = 64
_HIERARCHY_CACHE_MAX_BYTES = 256 * 1024


def _hierarchy(header: bytes, path: str) -> tuple[Skeleton, tuple[tuple[str, ...], ...], tuple[str, ...]]:
    """The parsed hierarchy before MOTION; a cached parse is handed out as a fresh Skeleton (own arrays)."""
    hit = _HIERARCHY_CACHE.get(header)
    if hit is None:
        hit = _parse_hierarchy(_decode(header), path, found_motion=True)
        if len(header) <= _HIERARCHY_CACHE_MAX_BYTES:
            while len(_HIERARCHY_CACHE) >= _HIERARCHY_CACHE_SIZE:
                _HIERARCHY_CACHE.pop(next(iter(_HIERARCHY_CACHE)), None)
            _HIERARCHY_CACHE[header] = hit
    skel, channels, orders = hit
    ends = {k: v.copy() for k, v in skel.end_sites.items()}
    return Skeleton(skel.names, skel.parents.copy(), skel.offsets.copy(), ends), channels, orders


def _decode(header: bytes) -> str:
    try:
        return header.decode("utf-8")
    except UnicodeDecodeError:
        return header.decode("latin-1")  # joint names from old exporters; every byte maps to a char


def _line_of(data: bytes, pos: int) -> int:
    """1-based line number of byte offset ``pos``."""
    return data.count(b"\n", 0, pos) + 1


def _next_line(data: bytes, pos: int) -> int:
    nl = data.find(b"\n", pos)
    return len(data) if nl < 0 else nl + 1


def _header_value(
    data: bytes, pos: int, prev_line: int, pattern: re.Pattern, label: str, path: str
) -> tuple[str, int, int]:
    """The value after ``label`` on the next non-blank line; returns (value text, line, next position)."""
    line = prev_line
    while True:
        line += 1
        if pos >= len(data):
            raise BVHError(path, line - 1, f"missing '{label}' line after MOTION (file ends)")
        end = _next_line(data, pos)
        text = _decode(data[pos:end]).strip()
        pos = end
        if text:
            break
    m = pattern.match(text)
    if m is None:
        raise BVHError(path, line, f"missing '{label}' line after MOTION (found {text[:40]!r})")
    return m.group(1).strip(), line, pos


def _parse_frames_count(text: str, line: int, path: str) -> int:
    if not text:
        raise BVHError(path, line, "Frames: has no value")
    if re.fullmatch(r"-[0-9]+", text):
        raise BVHError(path, line, f"Frames: is negative ({text})")
    if not re.fullmatch(r"\+?[0-9]+", text):
        raise BVHError(path, line, f"Frames: is not a non-negative integer ({text[:40]!r})")
    n = int(text)
    if n > MAX_FRAMES:
        raise BVHError(path, line, f"Frames: {n} is absurd (more than {MAX_FRAMES:,}); corrupt header?")
    return n


def _parse_frame_time(text: str, line: int, path: str) -> float:
    if not text:
        raise BVHError(path, line, "Frame Time: has no value")
    try:
        value = float(text) if _FLOAT_TEXT.fullmatch(text) or text.lower().lstrip("+-") in ("nan", "inf") else None
    except ValueError:
        value = None
    if value is None:
        raise BVHError(path, line, f"Frame Time: is not a number ({text[:40]!r})")
    if math.isnan(value):
        raise BVHError(path, line, "Frame Time: is NaN")
    if value <= 0:
        raise BVHError(path, line, f"Frame Time: must be positive, got {text}")
    if value > MAX_FRAME_TIME_S:
        raise BVHError(path, line, f"Frame Time: {text} s is absurd (more than {MAX_FRAME_TIME_S:g} s per frame)")
    return value


class _Tokens:
    """Whitespace tokens of the header; line numbers are worked out only when an error needs one."""

    def __init__(self, header: str) -> None:
        self.header = header
        self.toks = header.split()
        self._lines: list[int] | None = None

    def line(self, i: int) -> int:
        if self._lines is None:
            self._lines = []
            for ln, text in enumerate(self.header.split("\n"), start=1):
                self._lines.extend([ln] * len(text.split()))
        return self._lines[min(i, len(self._lines) - 1)] if self._lines else 1


def _parse_hierarchy(
    header: str, path: str, found_motion: bool
) -> tuple[Skeleton, tuple[tuple[str, ...], ...], tuple[str, ...]]:
    """Parse everything before MOTION, iteratively (an explicit stack, no recursion)."""
    tk = _Tokens(header)
    toks = tk.toks
    n = len(toks)

    def fail(i: int, reason: str) -> BVHError:
        return BVHError(path, tk.line(i), reason)

    if not toks:
        raise BVHError(path, 1, "no HIERARCHY (file starts with MOTION)")
    if toks[0] != "HIERARCHY":
        raise fail(0, f"no HIERARCHY: file starts with {toks[0][:40]!r}")

    names: list[str] = []
    name_set: set[str] = set()
    parents: list[int] = []
    offsets: list[list[float] | None] = []
    channels: list[tuple[str, ...] | None] = []
    decl_tok: list[int] = []  # token index of each joint's ROOT/JOINT keyword
    end_offset: dict[int, list[float] | None] = {}
    stack: list[tuple[bool, int]] = []  # (is End Site, joint index)
    pending: tuple[str, int, int] | None = None  # declared ROOT/JOINT/End Site waiting for "{"
    root_done = False
    keywords = _KEYWORDS
    i = 1

    def args_end(start: int) -> int:
        """Index of the first keyword at or after ``start`` (a statement's arguments end there)."""
        j = start
        while j < n and toks[j] not in keywords:
            j += 1
        return j

    while i < n:
        tok = toks[i]
        if pending is not None and tok != "{":
            raise fail(i, f"expected '{{' after {pending[0]} on line {tk.line(pending[2])}, found {tok[:40]!r}")
        if tok == "OFFSET":
            if not stack:
                raise fail(i, "OFFSET outside ROOT")
            j = i + 4
            if j > n or (j < n and toks[j] not in keywords) or not keywords.isdisjoint(toks[i + 1 : j]):
                j = args_end(i + 1)
                raise fail(i, f"OFFSET needs 3 values, got {j - i - 1}")
            off = _offset_values(toks[i + 1 : j], i, fail)
            is_end, index = stack[-1]
            store = end_offset if is_end else offsets
            if store[index] is not None:
                raise fail(i, "second OFFSET in the same block")
            store[index] = off
            i = j
        elif tok == "CHANNELS":
            if not stack:
                raise fail(i, "CHANNELS outside ROOT")
            is_end, index = stack[-1]
            if is_end:
                raise fail(i, "End Site cannot have CHANNELS")
            if channels[index] is not None:
                raise fail(i, f"second CHANNELS line for joint {names[index]!r}")
            count_text = toks[i + 1] if i + 1 < n else "nothing"
            if not count_text.isdigit() or not count_text.isascii():
                raise fail(i, f"CHANNELS needs a channel count, got {count_text[:40]!r}")
            count = int(count_text)
            j = i + 2 + count
            if j > n or (j < n and toks[j] not in keywords) or not keywords.isdisjoint(toks[i + 2 : j]):
                j = args_end(i + 2)
                raise fail(i, f"CHANNELS count {count} does not match the {j - i - 2} names that follow")
            chans = _channel_names(tuple(toks[i + 2 : j]))
            if isinstance(chans, str):
                raise fail(i, chans)
            channels[index] = chans
            i = j
        elif tok == "}":
            if not stack:
                raise fail(i, "unbalanced braces: '}' without a matching '{'")
            is_end, index = stack.pop()
            if is_end:
                if end_offset[index] is None:
                    raise fail(i, f"End Site of {names[index]!r} has no OFFSET")
            else:
                if offsets[index] is None:
                    raise fail(decl_tok[index], f"joint {names[index]!r} has no OFFSET")
                if channels[index] is None:
                    channels[index] = ()
            root_done = not stack
            i += 1
        elif tok == "{":
            if pending is None:
                raise fail(i, "'{' without a ROOT, JOINT or End Site before it")
            stack.append((pending[0] == "End Site", pending[1]))
            pending = None
            i += 1
        elif tok == "JOINT" or tok == "ROOT":
            if tok == "ROOT" and (root_done or stack):
                raise fail(i, "multiple ROOTs: only one skeleton per file is supported")
            if tok == "JOINT":
                if not stack:
                    raise fail(i, "JOINT outside ROOT (every JOINT must be inside the ROOT's braces)")
                if stack[-1][0]:
                    raise fail(i, "JOINT inside an End Site")
            j = i + 1
            while j < n and toks[j] not in keywords:
                j += 1
            name = " ".join(toks[i + 1 : j])
            if not name:
                raise fail(i, f"{tok} without a name")
            if name in name_set:
                raise fail(i, f"duplicate joint name {name!r}")
            name_set.add(name)
            names.append(name)
            parents.append(stack[-1][1] if stack else -1)
            offsets.append(None)
            channels.append(None)
            decl_tok.append(i)
            pending = (f"{tok} {name}", len(names) - 1, i)
            i = j
        elif tok == "End":
            if i + 1 >= n or toks[i + 1] != "Site":
                raise fail(i, "'End' must be followed by 'Site'")
            if not stack:
                raise fail(i, "End Site outside ROOT")
            is_end, parent = stack[-1]
            if is_end:
                raise fail(i, "End Site inside an End Site")
            if parent in end_offset:
                raise fail(i, f"joint {names[parent]!r} has more than one End Site")
            end_offset[parent] = None
            pending = ("End Site", parent, i)
            i += 2
        elif tok == "HIERARCHY":
            raise fail(i, "second HIERARCHY keyword")
        else:
            where = "after the hierarchy (expected MOTION)" if root_done else "in the hierarchy"
            raise fail(i, f"unexpected {tok[:40]!r} {where}")
    if pending is not None or stack:
        depth = len(stack) + (pending is not None)
        where = "before MOTION" if found_motion else "at end of file"
        line = header.count("\n") + 1 if found_motion else tk.line(n - 1)
        raise BVHError(path, line, f"truncated hierarchy: {depth} unclosed '{{' {where} (unbalanced braces)")
    if not names:
        raise fail(n - 1, "HIERARCHY has no ROOT")

    end_sites = {k: np.array(v) for k, v in end_offset.items()}
    skel = Skeleton(tuple(names), np.array(parents, dtype=np.int64), np.array(offsets, dtype=np.float64), end_sites)
    chans = tuple(c or () for c in channels)
    return skel, chans, tuple(_rotation_order(c) for c in chans)


def _offset_values(args: list[str], i: int, fail) -> list[float]:
    try:
        x, y, z = float(args[0]), float(args[1]), float(args[2])
        if math.isfinite(x + y + z) and "_" not in args[0] + args[1] + args[2]:
            return [x, y, z]
    except ValueError:
        pass
    for a in args:
        if not _FLOAT_TEXT.fullmatch(a) or not math.isfinite(float(a)):
            kind = "non-finite" if a.lower().lstrip("+-") in ("nan", "inf", "infinity") else "non-numeric"
            if kind == "non-numeric" and _FLOAT_TEXT.fullmatch(a):
                kind = "non-finite (overflowing)"
            raise fail(i, f"{kind} OFFSET value {a[:40]!r}")
    raise AssertionError("unreachable")


@lru_cache(maxsize=1024)
def _channel_names(given: tuple[str, ...]) -> tuple[str, ...] | str:
    """Canonical channel names (``Xposition``...) for a CHANNELS line, or the reason they are bad."""
    chans: list[str] = []
    for g in given:
        spec = _CHANNELS.get(g.lower())
        if spec is None:
            return f"unknown channel name {g[:40]!r} (expected X/Y/Z position/rotation)"
        if spec[0] in chans:
            return f"channel {spec[0]} listed twice"
        chans.append(spec[0])
    return tuple(chans)


@lru_cache(maxsize=256)
def _rotation_order(chans: tuple[str, ...]) -> str:
    """Axes of the rotation channels in file order, missing axes appended (angle 0); "ZYX" if none."""
    axes = "".join(c[0] for c in chans if c.endswith("rotation"))
    if not axes:
        return "ZYX"
    return axes + "".join(a for a in _AXES if a not in axes)


def _parse_frames(
    data: bytes, pos: int, first_line: int, n_channels: int, n_frames: int, frames_line: int, path: str
) -> np.ndarray:
    """The motion block as a (T, C) array, checked: C values per non-blank row, finite, T == Frames:.

    The bulk parse is numpy's C text reader (``np.loadtxt``; with numpy >= 1.23 it is faster than
    ``np.fromstring`` and checks that every row has the same number of columns). If it fails, or
    anything does not add up, :func:`_parse_rows` re-reads the block row by row: it is the reference,
    says which line is bad and why, and is what counts if the two ever disagree.
    """
    block = data[pos:]
    empty = not block or block.isspace()
    if n_channels and not empty:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # e.g. "input contained no data": let the reference judge
                values = np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2, encoding="latin-1")
        except (ValueError, UserWarning):
            values = None
        if values is not None and values.shape == (n_frames, n_channels) and np.isfinite(values).all():
            return values
    elif empty and (n_channels == 0 or n_frames == 0):
        return np.empty((n_frames, n_channels))
    values, row_lines = _parse_rows(block, first_line, n_channels, path)
    if n_channels == 0:  # every row is blank: there is nothing to count rows by
        return np.empty((n_frames, 0))
    rows = len(values)
    if rows > n_frames:
        raise BVHError(
            path, row_lines[n_frames],
            f"more data rows ({rows}) than Frames: {n_frames} (line {frames_line}); first extra row here",
        )  # fmt: skip
    if rows < n_frames:
        last = f", the last on line {row_lines[-1]}" if rows else ""
        raise BVHError(path, frames_line, f"Frames: {n_frames} but only {rows} data rows follow{last} (truncated?)")
    return values


def _parse_rows(block: bytes, first_line: int, n_channels: int, path: str) -> tuple[np.ndarray, list[int]]:
    """Reference row-by-row parse of the motion block: (values (R, C), line of each row), or the first error.

    Tokens are split on whitespace as ``np.loadtxt`` splits them (the block read as latin-1) and each
    must be a plain decimal number (optional sign, digits, point, exponent) that is finite.
    """
    rows: list[list[float]] = []
    row_lines: list[int] = []
    for k, line in enumerate(block.decode("latin-1").split("\n")):
        toks = line.split()
        if not toks:
            continue
        ln = first_line + k
        row = len(rows) + 1
        if len(toks) != n_channels:
            many = "many" if len(toks) > n_channels else "few"
            raise BVHError(path, ln, f"frame {row}: too {many} values ({len(toks)}, expected {n_channels})")
        for col, t in enumerate(toks):
            if _FLOAT_TEXT.fullmatch(t):
                if math.isfinite(float(t)):
                    continue
                kind = "non-finite (overflowing)"
            elif t.lower().lstrip("+-") in ("nan", "inf", "infinity"):
                kind = "non-finite (NaN/Inf)"
            else:
                kind = "non-numeric"
            raise BVHError(path, ln, f"frame {row}: {kind} value {t[:40]!r} in column {col + 1}")
        rows.append([float(t) for t in toks])
        row_lines.append(ln)
    return np.array(rows, dtype=np.float64).reshape(len(rows), n_channels), row_lines


def _scatter(
    values: np.ndarray, skel: Skeleton, channels: tuple[tuple[str, ...], ...], orders: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Map the (T, C) channel columns onto euler (T, J, 3) and translations (T, J, 3)."""
    t, j = values.shape[0], len(skel)
    rot_src, rot_dst, pos_src, pos_dst = _column_maps(channels, orders)
    euler = np.zeros((t, j * 3))
    euler[:, rot_dst] = values[:, rot_src]
    translations = np.tile(skel.offsets.reshape(1, -1), (t, 1))
    translations[:, pos_dst] = values[:, pos_src]
    return euler.reshape(t, j, 3), translations.reshape(t, j, 3)


@lru_cache(maxsize=256)
def _column_maps(
    channels: tuple[tuple[str, ...], ...], orders: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """File columns of rotation/position channels and where they go in the flattened (J*3) arrays."""
    maps: tuple[list[int], ...] = ([], [], [], [])
    col = 0
    for joint, chans in enumerate(channels):
        for c in chans:
            _, kind, axis = _CHANNELS[c.lower()]
            if kind == "rotation":
                maps[0].append(col)
                maps[1].append(joint * 3 + orders[joint].index(_AXES[axis]))
            else:
                maps[2].append(col)
                maps[3].append(joint * 3 + axis)
            col += 1
    return tuple(np.array(m, dtype=np.intp) for m in maps)


# --------------------------------------------------------------------------------------------- writing


def dumps(motion: Motion) -> str:
    """The clip as standard BVH text (tab indentation, End Sites, the clip's own channel layout)."""
    frames = _frame_matrix(motion)
    chunks = [_header_text(motion)]
    for a in range(0, frames.shape[0], _WRITE_CHUNK_ROWS):
        chunks.append(_format_rows(frames[a : a + _WRITE_CHUNK_ROWS]))
    return "".join(chunks)


def write(motion: Motion, path: str | os.PathLike) -> None:
    """Write the clip atomically (reslgan.common.atomic: a temp file in the same folder, fsynced, then renamed)."""
    path = Path(path)
    header = _header_text(motion)
    frames = _frame_matrix(motion)
    with atomic_output(path, fsync=True) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(header)
        for a in range(0, frames.shape[0], _WRITE_CHUNK_ROWS):
            fh.write(_format_rows(frames[a : a + _WRITE_CHUNK_ROWS]))


def _fmt(x: float) -> str:
    return f"{x:.6f}"


def _header_text(motion: Motion) -> str:
    """HIERARCHY ... Frame Time, built with an explicit stack (deep skeletons cannot recurse)."""
    skel = motion.skeleton
    if len(set(skel.names)) != len(skel.names):
        raise ValueError(f"{motion.source or 'motion'}: duplicate joint names cannot be written to BVH")
    children: list[list[int]] = [[] for _ in range(len(skel))]
    for j in range(1, len(skel)):
        children[int(skel.parents[j])].append(j)
    out = ["HIERARCHY"]
    stack: list[tuple[str, int, int]] = [("joint", 0, 0)]
    while stack:
        kind, j, depth = stack.pop()
        ind = "\t" * depth
        if kind == "close":
            out.append(f"{ind}}}")
        elif kind == "end":
            site = skel.end_sites[j]
            out += [f"{ind}End Site", f"{ind}{{", f"{ind}\tOFFSET {' '.join(_fmt(v) for v in site)}", f"{ind}}}"]
        else:
            name = skel.names[j]
            bad = any(c.isspace() and c != " " for c in name) or not _KEYWORDS.isdisjoint(name.split())
            if not name or bad or name.strip() != name or "  " in name:
                raise ValueError(f"joint name {name!r} cannot be written to BVH (would not read back)")
            chans = motion.channels[j]
            out += [
                f"{ind}{'ROOT' if j == 0 else 'JOINT'} {name}",
                f"{ind}{{",
                f"{ind}\tOFFSET {' '.join(_fmt(v) for v in skel.offsets[j])}",
                f"{ind}\tCHANNELS {len(chans)}{''.join(' ' + c for c in chans)}",
            ]
            stack.append(("close", j, depth))
            if j in skel.end_sites:
                stack.append(("end", j, depth + 1))
            stack.extend(("joint", c, depth + 1) for c in reversed(children[j]))
    out += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {1.0 / motion.fps:.10g}"]
    return "\n".join(out) + "\n"


def _frame_matrix(motion: Motion) -> np.ndarray:
    """(T, C) channel values in file column order, from euler and translations."""
    t, j = motion.euler.shape[:2]
    both = np.concatenate([motion.translations.reshape(t, j * 3), motion.euler.reshape(t, j * 3)], axis=1)
    cols = []
    for joint, chans in enumerate(motion.channels):
        order = motion.rotation_orders[joint]
        if sorted(order) != list(_AXES):
            raise ValueError(f"joint {motion.skeleton.names[joint]!r}: bad rotation order {order!r}")
        for c in chans:
            spec = _CHANNELS.get(c.lower())
            if spec is None:
                raise ValueError(f"joint {motion.skeleton.names[joint]!r}: unknown channel {c!r}")
            _, kind, axis = spec
            if kind == "position":
                cols.append(joint * 3 + axis)
            else:
                cols.append(j * 3 + joint * 3 + order.index(_AXES[axis]))
    frames = both[:, cols]
    if not np.isfinite(frames).all():
        bad = np.argwhere(~np.isfinite(frames))[0]
        raise ValueError(f"{motion.source or 'motion'}: non-finite value at frame {bad[0]}, channel {bad[1]}")
    return frames


def _format_rows(rows: np.ndarray) -> str:
    """Rows of channel values as text lines, ``%.6f`` each (one big %-format: fast, exact rounding)."""
    if rows.size == 0:
        return "\n" * rows.shape[0]
    line = " ".join(["%.6f"] * rows.shape[1]) + "\n"
    return (line * rows.shape[0]) % tuple(rows.ravel().tolist())
