"""Resumable, checksummed, locked download of CMU BVH trials from a URL template or a local mirror.

Why: the CMU mirror is ~800 MB over flaky links, so a download must survive drops (HTTP Range resume),
never leave a half or wrong file where the pipeline reads (always ``.part`` + ``os.replace``), reject what
is not BVH (HTML error pages) and pin every trial's sha256 in a lock file so a rerun, or a different
mirror, yields byte-identical inputs. Standard library only (urllib), plus tqdm for the progress bar.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import http.client
import json
import os
import re
import shutil
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from reslgan.atomic import atomic_output
from reslgan.cmu_index import CmuIndexError, format_trial_id, parse_trial_id

__all__ = [
    "DEFAULT_SOURCE",
    "DownloadError",
    "SourceUnreachableError",
    "FetchResult",
    "fetch",
    "copy_local",
    "resolve_source",
    "download_trials",
    "read_lock",
    "write_lock",
    "sha256_file",
]

DEFAULT_SOURCE = "https://raw.githubusercontent.com/una-dinosauria/cmu-mocap/master/data/{subject:03d}/{trial}.bvh"
# Layouts tried, in order, inside a local mirror folder given without a template.
MIRROR_LAYOUTS = (
    "{subject:03d}/{trial}.bvh",
    "{trial}.bvh",
    "{subject:02d}/{trial}.bvh",
    "data/{subject:03d}/{trial}.bvh",
)
CHUNK = 64 * 1024
_HEAD_BYTES = 512
_USER_AGENT = "reslgan-download/1 (+python urllib)"
_OFFLINE_HINT = (
    "If you are offline or the mirror moved, set the config key `download.source` to a local mirror folder "
    "(layout {subject:03d}/{trial}.bvh or flat {trial}.bvh) or to another URL template with {subject} and "
    "{trial}; or skip downloading with `source: bvh_dir` (BVH files already on disk, with a labels table) or "
    "`source: synthetic`."
)


class DownloadError(RuntimeError):
    """A trial could not be fetched or verified; the message names the URL/file and the reason."""

    def __init__(self, message: str, *, url: str | None = None, status: int | None = None) -> None:
        super().__init__(message)
        self.url = url
        self.status = status


class SourceUnreachableError(DownloadError):
    """The host could not be reached at all (DNS, refused, connect timeout) after every retry."""


@dataclass(frozen=True)
class FetchResult:
    """What ``fetch``/``copy_local`` put at ``path``; ``resumed`` is True when an HTTP Range resume was used."""

    path: Path
    sha256: str
    size: int
    resumed: bool


class _Retryable(Exception):
    """One failed attempt that may succeed later; ``kind`` is connect/timeout/dropped/truncated/http."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


# --- small helpers -----------------------------------------------------------------------------------------


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _part_path(dest: Path) -> Path:
    return dest.with_suffix(dest.suffix + ".part")


def _unlink(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def _bvh_head_problem(head: bytes) -> str | None:
    """None if ``head`` (the first bytes of a file) looks like BVH, else a short description of what it is."""
    text = head[3:] if head.startswith(b"\xef\xbb\xbf") else head
    stripped = text.lstrip()
    if stripped.startswith(b"HIERARCHY"):
        return None
    if not stripped:
        return "an empty body" if not head else "only whitespace"
    snippet = stripped[:60].decode("utf-8", errors="replace")
    if re.match(rb"(?i)<(!doctype|html|head|body|\?xml)", stripped):
        return f"an HTML/XML page starting {snippet!r}"
    return f"content starting {snippet!r}, not 'HIERARCHY'"


def _finalize(part: Path, dest: Path, what: str, expected_sha256: str | None, resumed: bool) -> FetchResult:
    """Check the finished ``.part`` (BVH head, sha256) and move it onto ``dest``; delete it on any failure."""
    with open(part, "rb") as fh:
        head = fh.read(_HEAD_BYTES)
    problem = _bvh_head_problem(head)
    if problem is not None:
        _unlink(part)
        raise DownloadError(f"{what} is not a BVH file: got {problem}", url=what)
    digest = sha256_file(part)
    if expected_sha256 is not None and digest != expected_sha256.lower():
        _unlink(part)
        raise DownloadError(
            f"{what}: sha256 mismatch: expected {expected_sha256.lower()}, got {digest} (file discarded)", url=what
        )
    size = part.stat().st_size
    os.replace(part, dest)
    return FetchResult(dest, digest, size, resumed)


# --- fetch -------------------------------------------------------------------------------------------------


def fetch(
    url: str,
    dest: Path,
    *,
    timeout: float = 30,
    retries: int = 4,
    backoff: float = 1.0,
    progress: bool = True,
    expected_sha256: str | None = None,
) -> FetchResult:
    """Download ``url`` (http, https or file://) to ``dest`` atomically, resuming a leftover ``dest.part``.

    Retries (``retries`` extra attempts, sleeping ``backoff * 2**k`` s) on connection errors, socket timeouts
    (``timeout`` applies to the connect and to every read), 5xx/408/429 and bodies shorter than
    Content-Length; other 4xx fail at once. The body must start with ``HIERARCHY`` (after an optional BOM and
    whitespace) and match ``expected_sha256`` when given; otherwise the ``.part`` is deleted and
    DownloadError raised. Nothing is ever written at ``dest`` except by the final ``os.replace``.
    Raises SourceUnreachableError when every attempt failed to connect (DNS failure, refused, unreachable).
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    scheme = urllib.parse.urlsplit(url).scheme.lower()
    if scheme == "file":
        src = Path(urllib.request.url2pathname(urllib.parse.urlsplit(url).path))
        return copy_local(src, dest, expected_sha256=expected_sha256)
    if scheme not in ("http", "https"):
        raise DownloadError(f"unsupported URL scheme {scheme!r} in {url!r} (use http, https or file)", url=url)

    part = _part_path(dest)
    attempts = max(0, int(retries)) + 1
    failures: list[_Retryable] = []
    restarts = 0
    while len(failures) < attempts:
        if failures:
            time.sleep(min(backoff * 2 ** (len(failures) - 1), 60.0))
        try:
            outcome = _attempt(url, part, timeout=timeout, progress=progress, desc=dest.name,
                               expected_sha256=expected_sha256)
        except _Retryable as exc:
            failures.append(exc)
            continue
        if outcome == "restart":
            # The .part was stale (server rejected our Range): start over without counting a failure.
            restarts += 1
            if restarts > 2:
                _unlink(part)
                raise DownloadError(f"{url}: server keeps rejecting resumed downloads", url=url)
            continue
        return _finalize(part, dest, url, expected_sha256, resumed=outcome == "resumed")

    last = failures[-1]
    if all(f.kind == "connect" for f in failures):
        raise SourceUnreachableError(f"could not reach {url} after {attempts} attempt(s): {last}", url=url)
    reasons = "; ".join(f"attempt {i + 1}: {f}" for i, f in enumerate(failures))
    if last.kind == "timeout":
        msg = f"{url}: timed out (no data for {timeout:g} s), gave up after {attempts} attempt(s) ({reasons})"
    else:
        msg = f"{url}: download failed after {attempts} attempt(s) ({reasons})"
    if part.exists():
        msg += f"; the partial data in {part} is resumed on the next run"
    raise DownloadError(msg, url=url)


def _parse_content_range(value: str | None) -> tuple[int | None, int | None]:
    """``"bytes 100-199/200" -> (100, 200)``, ``"bytes */200" -> (None, 200)``; unknown parts are None."""
    if not value:
        return None, None
    m = re.match(r"\s*bytes\s+(?:(\d+)-\d+|\*)/(\d+|\*)", value)
    if not m:
        return None, None
    start = int(m.group(1)) if m.group(1) is not None else None
    total = int(m.group(2)) if m.group(2) != "*" else None
    return start, total


def _attempt(url: str, part: Path, *, timeout: float, progress: bool, desc: str,
             expected_sha256: str | None) -> str:
    """One HTTP request. Returns "fresh"/"resumed" when ``part`` is complete, "restart" to start over."""
    offset = part.stat().st_size if part.exists() else 0
    headers = {"User-Agent": _USER_AGENT, "Accept-Encoding": "identity"}
    if offset:
        headers["Range"] = f"bytes={offset}-"
    request = urllib.request.Request(url, headers=headers)
    try:
        response = urllib.request.urlopen(request, timeout=timeout)
    except urllib.error.HTTPError as exc:
        status = exc.code
        content_range = exc.headers.get("Content-Range") if exc.headers else None
        exc.close()
        if status == 416 and offset:
            _, total = _parse_content_range(content_range)
            if total == offset:
                return "resumed"  # .part already complete; _finalize verifies it
            if total is None and expected_sha256 and sha256_file(part) == expected_sha256.lower():
                return "resumed"
            _unlink(part)
            return "restart"
        if status >= 500 or status in (408, 429):
            raise _Retryable("http", f"HTTP {status} {exc.reason}") from exc
        _unlink(part)
        raise DownloadError(f"{url}: HTTP {status} {exc.reason}", url=url, status=status) from exc
    except urllib.error.URLError as exc:
        # Raised while connecting (DNS, refused, connect timeout, TLS): the host is not reachable.
        raise _Retryable("connect", f"cannot connect: {exc.reason}") from exc
    except TimeoutError as exc:
        raise _Retryable("timeout", f"no response within {timeout:g} s") from exc
    except (http.client.HTTPException, ConnectionError, OSError) as exc:
        raise _Retryable("dropped", f"connection failed before the response: {exc!r}") from exc

    with response:
        status = response.status
        length_header = response.headers.get("Content-Length")
        length = int(length_header) if length_header and length_header.isdigit() else None
        if status == 206 and offset:
            start, _ = _parse_content_range(response.headers.get("Content-Range"))
            if start is not None and start != offset:
                _unlink(part)
                return "restart"
            mode, outcome = "ab", "resumed"
        elif status == 200:
            mode, outcome, offset = "wb", "fresh", 0  # a 200 to a Range request: server ignored it, restart
        else:
            _unlink(part)
            raise DownloadError(f"{url}: unexpected HTTP status {status} to a GET", url=url, status=status)

        received = 0
        head = b""
        checked = outcome == "resumed"  # a resumed .part was checked when its first bytes arrived
        bar = tqdm(total=(offset + length) if length is not None else None, initial=offset, unit="B",
                   unit_scale=True, unit_divisor=1024, desc=desc, disable=not progress, leave=False)
        try:
            with open(part, mode) as fh:
                while True:
                    try:
                        chunk = response.read1(CHUNK)  # what arrived: keep it even if the next read stalls
                    except TimeoutError as exc:
                        raise _Retryable("timeout", f"read stalled for {timeout:g} s after "
                                                    f"{offset + received} bytes") from exc
                    except (http.client.HTTPException, ConnectionError, OSError) as exc:
                        raise _Retryable("dropped", f"connection dropped after {offset + received} bytes: "
                                                    f"{exc!r}") from exc
                    if not chunk:
                        break
                    if not checked:
                        head += chunk[:_HEAD_BYTES]
                        stripped = head.removeprefix(b"\xef\xbb\xbf").lstrip()
                        if len(stripped) >= len(b"HIERARCHY") or len(head) >= _HEAD_BYTES:
                            checked = True
                            problem = _bvh_head_problem(head)
                            if problem is not None:
                                raise DownloadError(f"{url} is not a BVH file: got {problem}", url=url)
                    fh.write(chunk)
                    received += len(chunk)
                    bar.update(len(chunk))
                fh.flush()
                os.fsync(fh.fileno())
        except DownloadError:
            _unlink(part)
            raise
        finally:
            bar.close()
        if length is not None and received < length:
            raise _Retryable("truncated", f"body truncated: got {received} of {length} bytes")
        return outcome


# --- local mirror ------------------------------------------------------------------------------------------


def copy_local(src: Path, dest: Path, *, expected_sha256: str | None = None) -> FetchResult:
    """Copy a BVH from a local mirror to ``dest`` through ``dest.part`` with the same checks as ``fetch``."""
    src, dest = Path(src), Path(dest)
    if not src.is_file():
        raise DownloadError(f"{src}: not found in the local mirror", url=str(src))
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = _part_path(dest)
    try:
        with open(src, "rb") as fin, open(part, "wb") as fout:
            shutil.copyfileobj(fin, fout, CHUNK)
            fout.flush()
            os.fsync(fout.fileno())
    except OSError as exc:
        _unlink(part)
        raise DownloadError(f"{src}: cannot copy to {part}: {exc}", url=str(src)) from exc
    return _finalize(part, dest, str(src), expected_sha256, resumed=False)


def resolve_source(source: str, trial: str) -> str:
    """The URL (http/https/file) or local file path of ``trial`` in ``source``.

    ``source`` is a URL template with ``{subject}`` (int) and ``{trial}`` ("07_01"), a local path template,
    or a mirror folder (layouts in MIRROR_LAYOUTS tried in order; the first is returned if none exists).
    """
    subject, number = parse_trial_id(trial)
    tid = format_trial_id(subject, number)
    fields = {"subject": subject, "trial": tid, "trial_number": number}
    if "{" in source:
        try:
            return source.format(**fields)
        except (KeyError, IndexError, ValueError) as exc:
            raise DownloadError(
                f"bad download.source template {source!r}: {exc!r}; use {{subject}} (int, e.g. {{subject:03d}}) "
                f"and {{trial}} (e.g. '07_01')"
            ) from exc
    if "://" in source:
        raise DownloadError(f"download.source URL {source!r} has no {{trial}} placeholder")
    folder = Path(source).expanduser()
    if not folder.is_dir():
        raise DownloadError(f"download.source folder {folder} does not exist. {_OFFLINE_HINT}")
    candidates = [folder / layout.format(**fields) for layout in MIRROR_LAYOUTS]
    for cand in candidates:
        if cand.is_file():
            return str(cand)
    return str(candidates[0])


# --- lock file ---------------------------------------------------------------------------------------------


def read_lock(lock_path: Path) -> dict[str, dict]:
    """Lock entries ``{trial: {url, sha256, size, fetched_at}}``; empty when the file does not exist."""
    lock_path = Path(lock_path)
    if not lock_path.exists():
        return {}
    try:
        data = json.loads(lock_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise DownloadError(f"{lock_path}: unreadable download lock file: {exc}") from exc
    if not isinstance(data, dict) or not all(
        isinstance(v, dict) and {"sha256", "size"} <= v.keys() for v in data.values()
    ):
        raise DownloadError(f"{lock_path}: lock file must map trial ids to {{url, sha256, size, fetched_at}}")
    return data


def write_lock(lock_path: Path, entries: dict[str, dict]) -> None:
    """Write the lock file atomically (temp file in the same folder, then os.replace), keys sorted."""
    with atomic_output(lock_path, fsync=True) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        json.dump(entries, fh, indent=2, sort_keys=True)
        fh.write("\n")


# --- many trials -------------------------------------------------------------------------------------------


def _row(trial: str, path: Path | None, status: str, *, sha256: str = "", size: int = 0, url: str = "",
         reason: str = "") -> dict:
    return {"trial": trial, "path": str(path) if path else "", "sha256": sha256, "size": size,
            "status": status, "url": url, "reason": reason}


def download_trials(
    trials: Iterable[str],
    source: str,
    out_dir: Path,
    lock_path: Path,
    *,
    on_bad_input: str = "fail",
    timeout: float = 30,
    retries: int = 4,
    backoff: float = 1.0,
    progress: bool = True,
) -> list[dict]:
    """Make ``out_dir/<trial>.bvh`` exist and match ``lock_path`` for every CMU trial id ("07_01").

    ``source``: URL template (default DEFAULT_SOURCE), ``file://`` template, or local mirror folder/template.
    A file on disk that is in the lock is only verified (size + sha256); a locked trial whose file is missing
    is re-fetched and must match the locked sha256; anything else is fetched and added to the lock (rewritten
    atomically after each new trial). Returns one row per trial: trial, path, sha256, size, status
    ("cached", "fetched" or "rejected"), url, reason. ``on_bad_input="skip"`` turns a per-trial failure
    (404, not BVH, checksum) into a "rejected" row; "fail" raises DownloadError. An unreachable source, a
    missing mirror folder or a bad template always raises, with a hint to change config `download.source`.
    """
    if on_bad_input not in ("fail", "skip"):
        raise ValueError(f"on_bad_input must be 'fail' or 'skip', got {on_bad_input!r}")
    out_dir, lock_path = Path(out_dir), Path(lock_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    lock = read_lock(lock_path)
    rows: list[dict] = []
    for raw in trials:
        try:
            tid = format_trial_id(*parse_trial_id(raw))
        except CmuIndexError as exc:
            if on_bad_input == "skip":
                rows.append(_row(str(raw), None, "rejected", reason=str(exc)))
                continue
            raise DownloadError(str(exc)) from exc
        dest = out_dir / f"{tid}.bvh"
        entry = lock.get(tid)
        url = resolve_source(source, tid)
        try:
            if dest.is_file() and entry is not None:
                size = dest.stat().st_size
                digest = sha256_file(dest)
                if size != int(entry["size"]) or digest != entry["sha256"]:
                    raise DownloadError(
                        f"{dest}: CMU trial {tid} changed since it was locked in {lock_path}: expected "
                        f"sha256 {entry['sha256']} ({entry['size']} B), found {digest} ({size} B); delete the "
                        "file to re-download or update the lock"
                    )
                rows.append(_row(tid, dest, "cached", sha256=digest, size=size, url=entry.get("url", "")))
                continue
            kwargs = {"timeout": timeout, "retries": retries, "backoff": backoff, "progress": progress}
            expected = entry["sha256"] if entry is not None else None
            if "://" in url:
                result = fetch(url, dest, expected_sha256=expected, **kwargs)
                locked_url = url
            else:
                result = copy_local(Path(url), dest, expected_sha256=expected)
                locked_url = Path(url).resolve().as_uri()
        except SourceUnreachableError as exc:
            raise SourceUnreachableError(
                f"download source {source!r} could not be reached for CMU trial {tid}: {exc}. {_OFFLINE_HINT}",
                url=exc.url,
            ) from exc
        except DownloadError as exc:
            if on_bad_input == "skip":
                rows.append(_row(tid, None, "rejected", url=url, reason=str(exc)))
                continue
            if f"trial {tid}" not in str(exc):
                raise DownloadError(f"CMU trial {tid}: {exc}", url=exc.url, status=exc.status) from exc
            raise
        lock[tid] = {
            "url": locked_url,
            "sha256": result.sha256,
            "size": result.size,
            "fetched_at": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        }
        write_lock(lock_path, lock)
        rows.append(_row(tid, dest, "fetched", sha256=result.sha256, size=result.size, url=locked_url))
    return rows
