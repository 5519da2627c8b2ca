"""Checksummed, locked download of CMU BVH trials from a URL template or a local mirror, through pooch.

Why: the pipeline must read byte-identical inputs on every run and never a half or wrong file. pooch does
the HTTP part (timeouts, retries, progress bar, a temporary file moved into place only after its sha256
matched). This module adds what is ours: ``download.lock`` as pooch's registry (the first download records
sha256 + size, every rerun verifies them), rejecting a body that is not BVH (an HTML error page) before it is
moved into place, local mirror folders and ``file://`` templates, and errors that name the trial and, when
the source cannot be reached, the config key to change. No HTTP Range resume (pooch has none): a dropped
connection re-downloads that one file, and CMU trials are small (0.02-3.4 MB in shared/mocap/cmu/mb2010).
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import os
import shutil
import sys
import urllib.parse
import urllib.request
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import pooch
import requests
import urllib3.exceptions

from reslgan.common.atomic import atomic_output
from reslgan.data.cmu_index import CmuIndexError, format_trial_id, parse_trial_id

__all__ = [
    "DEFAULT_SOURCE",
    "DownloadError",
    "SourceUnreachableError",
    "resolve_source",
    "download_trials",
    "read_lock",
    "write_lock",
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
# pooch's folder inside out_dir. Not out_dir itself: pooch takes a file already there (with no known hash) as
# done, so an unlocked trial would never be fetched, and a failed fetch must leave an old <trial>.bvh alone.
_STAGING = ".incoming"
_OFFLINE_HINT = (
    "If you are offline or the mirror moved, set the config key `download.source` to a local mirror folder "
    "(layout {subject:03d}/{trial}.bvh or flat {trial}.bvh) or to another URL template with {subject} and "
    "{trial}; or skip downloading with `source: bvh_dir` (BVH files already on disk, with a labels table) or "
    "`source: synthetic`."
)


class DownloadError(OSError):
    """A trial could not be fetched or verified; the message names the trial, URL or file and the reason.

    An OSError, so reslgan.common.logs and reslgan.cli report it as one ``error:`` line without importing this module.
    """

    def __init__(self, message: str, *, url: str | None = None, status: int | None = None) -> None:
        super().__init__(message)
        self.url = url
        self.status = status


class SourceUnreachableError(DownloadError):
    """No connection could be opened at all (DNS, refused, connect timeout) on any attempt."""


def _bvh_head_problem(head: bytes) -> str | None:
    """None if ``head`` (the first bytes of a file) looks like BVH, else a short description of what it is."""
    stripped = head.removeprefix(b"\xef\xbb\xbf").lstrip()
    if stripped.startswith(b"HIERARCHY"):
        return None
    if not stripped:
        return "an empty body" if not head else "only whitespace"
    snippet = stripped[:60].decode("utf-8", errors="replace")
    if stripped[:1] == b"<" and stripped[1:15].lower().startswith((b"!doctype", b"html", b"head", b"body", b"?xml")):
        return f"an HTML/XML page starting {snippet!r}"
    return f"content starting {snippet!r}, not 'HIERARCHY'"


def _check_bvh(path: Path | str, what: str) -> None:
    with open(path, "rb") as fh:
        problem = _bvh_head_problem(fh.read(_HEAD_BYTES))
    if problem is not None:
        raise DownloadError(f"{what} is not a BVH file: got {problem}", url=what)


# --- HTTP, through pooch -----------------------------------------------------------------------------------


class _BvhDownloader:
    """pooch's HTTPDownloader plus what pooch cannot know, run on its temporary file before the move.

    A 4xx other than 408/429 fails at once (pooch retries every request error), and a body that is not BVH is
    rejected at once (a retry would get the same page). Both raise DownloadError, which pooch does not retry.
    """

    def __init__(self, timeout: float, progress: bool) -> None:
        self._http = pooch.HTTPDownloader(progressbar=progress, chunk_size=CHUNK, timeout=timeout)

    def __call__(self, url: str, output_file: str, pup: pooch.Pooch | None) -> None:
        try:
            self._http(url, output_file, pup)
        except requests.HTTPError as exc:
            response = exc.response
            if response is not None and 400 <= response.status_code < 500 and response.status_code not in (408, 429):
                raise DownloadError(f"{url}: HTTP {response.status_code} {response.reason}", url=url,
                                    status=response.status_code) from exc  # fmt: skip
            raise
        _check_bvh(output_file, url)


def _unreachable(exc: requests.RequestException) -> bool:
    """True when the connection itself failed (DNS, refused, connect timeout): the source is unreachable."""
    if isinstance(exc, requests.ConnectTimeout):
        return True
    reason = getattr(exc.args[0], "reason", None) if exc.args else None
    return isinstance(exc, requests.ConnectionError) and isinstance(reason, urllib3.exceptions.NewConnectionError)


def _timed_out(exc: requests.RequestException) -> bool:
    """True for a read timeout, before the headers (ReadTimeout) or mid-body (requests wraps it otherwise)."""
    return isinstance(exc, requests.Timeout) or bool(
        exc.args and isinstance(exc.args[0], urllib3.exceptions.ReadTimeoutError)
    )


@contextmanager
def _pooch_log_to_stderr() -> Iterator[None]:
    """Point pooch's log handler at the current sys.stderr (it binds the one of import time), so its
    "Downloading ..." and retry lines reach a job's log through reslgan.common.logs."""
    handlers = [h for h in pooch.get_logger().handlers if isinstance(h, logging.StreamHandler)]
    previous = [h.setStream(sys.stderr) for h in handlers]
    try:
        yield
    finally:
        for handler, stream in zip(handlers, previous, strict=True):
            if stream is not None:
                handler.setStream(stream)


def _fetch_http(url: str, dest: Path, known_sha256: str | None, *, timeout: float, retries: int,
                progress: bool) -> None:
    """Download ``url`` to ``dest`` through pooch; ``known_sha256`` (from the lock) must match when given."""
    staging = dest.parent / _STAGING
    (staging / dest.name).unlink(missing_ok=True)  # left by a killed run: fetch again rather than trust it
    pup = pooch.create(path=staging, base_url="", registry={dest.name: known_sha256}, urls={dest.name: url},
                       retry_if_failed=retries)  # fmt: skip
    attempts = f"{retries + 1} attempt(s)"
    try:
        with _pooch_log_to_stderr():
            os.replace(pup.fetch(dest.name, downloader=_BvhDownloader(timeout, progress)), dest)
    except requests.RequestException as exc:
        if _unreachable(exc):
            reason = getattr(exc.args[0], "reason", exc)  # urllib3's error; its cause is the socket's
            raise SourceUnreachableError(f"could not reach {url} after {attempts}: cannot connect: "
                                         f"{reason.__cause__ or reason}", url=url) from exc  # fmt: skip
        if _timed_out(exc):
            raise DownloadError(f"{url}: timed out (no data for {timeout:g} s) after {attempts}", url=url) from exc
        raise DownloadError(f"{url}: download failed after {attempts}: {exc}", url=url) from exc
    except ValueError as exc:  # pooch's hash check against the lock; the download is already deleted
        raise DownloadError(f"{url}: does not match the lock: {exc}", url=url) from exc
    finally:
        with suppress(OSError):
            staging.rmdir()  # only when empty


# --- local mirror ------------------------------------------------------------------------------------------


def _copy_local(src: Path, dest: Path, known_sha256: str | None) -> None:
    """Copy a BVH from a local mirror to ``dest`` through a temporary file, with the same checks as HTTP."""
    if not src.is_file():
        raise DownloadError(f"{src}: not found in the local mirror", url=str(src))
    with atomic_output(dest, fsync=True) as tmp:
        shutil.copyfile(src, tmp)
        _check_bvh(tmp, str(src))
        digest = pooch.file_hash(str(tmp))
        if known_sha256 is not None and digest != known_sha256:
            raise DownloadError(f"{src}: sha256 mismatch: expected {known_sha256}, got {digest} (file discarded)",
                                url=str(src))  # fmt: skip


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


def _fetch(url: str, dest: Path, known_sha256: str | None, *, timeout: float, retries: int,
           progress: bool) -> str:
    """Put ``url`` (http, https, file:// or a path) at ``dest``; returns the URL to record in the lock."""
    scheme = urllib.parse.urlsplit(url).scheme.lower() if "://" in url else ""
    if scheme in ("http", "https"):
        _fetch_http(url, dest, known_sha256, timeout=timeout, retries=retries, progress=progress)
        return url
    if scheme not in ("", "file"):
        raise DownloadError(f"unsupported URL scheme {scheme!r} in {url!r} (use http, https or file)", url=url)
    src = Path(urllib.request.url2pathname(urllib.parse.urlsplit(url).path)) if scheme else Path(url)
    _copy_local(src, dest, known_sha256)
    return url if scheme else src.resolve().as_uri()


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
            "status": status, "url": url, "reason": reason}  # fmt: skip


def download_trials(
    trials: Iterable[str],
    source: str,
    out_dir: Path,
    lock_path: Path,
    *,
    on_bad_input: str = "fail",
    timeout: float = 30,
    retries: int = 4,
    progress: bool = True,
) -> list[dict]:
    """Make ``out_dir/<trial>.bvh`` exist and match ``lock_path`` for every CMU trial id ("07_01").

    ``source``: URL template (default DEFAULT_SOURCE), ``file://`` template, or local mirror folder/template.
    A file on disk that is in the lock is only verified (size + sha256); a locked trial whose file is missing
    is re-fetched and must match the locked sha256; anything else is fetched and added to the lock (rewritten
    atomically after each new trial). ``timeout`` (s) applies to the connect and to every read; ``retries``
    extra attempts follow a 5xx, a dropped connection or a timeout, after 1, 2, 3 ... s (pooch's schedule).
    Returns one row per trial: trial, path, sha256, size, status ("cached", "fetched" or "rejected"), url,
    reason. ``on_bad_input="skip"`` turns a per-trial failure (404, not BVH, checksum) into a "rejected" row;
    "fail" raises DownloadError. An unreachable source, a missing mirror folder or a bad template always
    raises, with a hint to change config `download.source`.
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
                size, digest = dest.stat().st_size, pooch.file_hash(str(dest))
                if size != int(entry["size"]) or digest != entry["sha256"]:
                    raise DownloadError(
                        f"{dest}: CMU trial {tid} changed since it was locked in {lock_path}: expected "
                        f"sha256 {entry['sha256']} ({entry['size']} B), found {digest} ({size} B); delete the "
                        "file to re-download or update the lock"
                    )
                rows.append(_row(tid, dest, "cached", sha256=digest, size=size, url=entry.get("url", "")))
                continue
            locked_url = _fetch(url, dest, entry["sha256"] if entry else None, timeout=timeout, retries=retries,
                                progress=progress)  # fmt: skip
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
        digest, size = pooch.file_hash(str(dest)), dest.stat().st_size
        lock[tid] = {"url": locked_url, "sha256": digest, "size": size,
                     "fetched_at": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")}  # fmt: skip
        write_lock(lock_path, lock)
        rows.append(_row(tid, dest, "fetched", sha256=digest, size=size, url=locked_url))
    return rows


# --- pinned files of public repositories -------------------------------------------------------------------

#: Where ``source: public`` fetches from: files at ``<base>/<owner>/<repo>/<commit>/<path>`` (config key
#: ``download.github_raw``; a mirror in the same layout, or a local folder or ``file://`` URL of one, works too).
GITHUB_RAW = "https://raw.githubusercontent.com"
#: The pinned table's columns ``download_pinned`` reads (``tools/pin_public_data.py`` writes the table).
PINNED_COLUMNS = ("path", "repo", "commit", "source_path", "sha256", "size")


def pinned_url(base: str, row: dict) -> str:
    """The URL (or local path) of one pinned file: ``<base>/<owner>/<repo>/<commit>/<path>``."""
    tail = "/".join(urllib.parse.quote(part) for part in (*row["repo"].split("/"), row["commit"],
                                                          *row["source_path"].split("/")))  # fmt: skip
    if "://" in base:
        return f"{base.rstrip('/')}/{tail}"
    return str(Path(base).expanduser() / urllib.parse.unquote(tail))


def download_pinned(rows: Iterable[dict], base: str, out_dir: Path, *, timeout: float = 30, retries: int = 4,
                    progress: bool = True) -> list[dict]:  # fmt: skip
    """Make ``out_dir/<path>`` exist with the pinned sha256 for every row of a pinned table (``PINNED_COLUMNS``).

    A file already there with the pinned hash is kept ("cached"); one with another hash is an error (the pinned
    data changed on disk: delete it to fetch it again); a missing one is fetched from ``pinned_url`` through pooch
    (retries, a temporary file moved into place only once its sha256 matched the pin) or copied from a local
    mirror with the same check ("fetched"). Any file that cannot be fetched or does not match its pin stops the
    whole download with a DownloadError naming it: the training data is the table, not what happened to arrive.
    Returns one row per file: path, sha256, size, status, url.
    """
    out_dir = Path(out_dir)
    done = []
    for row in rows:
        missing = [c for c in PINNED_COLUMNS if not row.get(c)]
        if missing:
            raise DownloadError(f"pinned file {row.get('path', '?')}: no {', '.join(missing)} in the table")
        dest = (out_dir / row["path"]).resolve()
        if out_dir.resolve() not in dest.parents:
            raise DownloadError(f"pinned file {row['path']}: the path leaves the download folder")
        url = pinned_url(base, row)
        if dest.is_file():
            digest = pooch.file_hash(str(dest))
            if digest != row["sha256"]:
                raise DownloadError(f"{dest}: changed since it was pinned ({row['repo']}@{row['commit'][:12]} "
                                    f"{row['source_path']}): expected sha256 {row['sha256']}, found {digest}; delete "
                                    "the file to download it again")  # fmt: skip
            done.append({"path": str(dest), "sha256": digest, "size": dest.stat().st_size, "status": "cached",
                         "url": url})  # fmt: skip
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        try:
            _fetch(url, dest, row["sha256"], timeout=timeout, retries=retries, progress=progress)
        except SourceUnreachableError as exc:
            raise SourceUnreachableError(f"{row['path']}: {exc}. If you are offline or use a mirror, set the config "
                                         "key `download.github_raw` to its base URL or folder (files at "
                                         "<base>/<owner>/<repo>/<commit>/<path>)", url=exc.url) from exc  # fmt: skip
        except DownloadError as exc:
            raise DownloadError(f"pinned file {row['path']} ({row['repo']}@{row['commit'][:12]}): {exc}",
                                url=exc.url, status=exc.status) from exc  # fmt: skip
        done.append({"path": str(dest), "sha256": row["sha256"], "size": dest.stat().st_size, "status": "fetched",
                     "url": url})  # fmt: skip
    return done
