"""Download against a real local HTTP server with injected faults, plus the CMU index parser."""

from __future__ import annotations

import hashlib
import json
import socket
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from reslgan.cmu_index import (
    CmuIndexError,
    capture_fps,
    format_trial_id,
    label_for,
    load_cmu_index,
    parse_index_text,
    parse_trial_id,
)
from reslgan.download import (
    DEFAULT_SOURCE,
    DownloadError,
    SourceUnreachableError,
    copy_local,
    download_trials,
    fetch,
    read_lock,
    resolve_source,
)

FAST = {"timeout": 2.0, "backoff": 0.01, "progress": False}


def make_bvh(frames: int, seed: int = 0) -> bytes:
    """A small but valid-looking BVH (~150 B per frame), larger than one 64 KiB read chunk."""
    head = (
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation Xrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\n"
        f"MOTION\nFrames: {frames}\nFrame Time: .0083333\n"
    )
    rows = "".join(
        f"{i * 0.01 + seed:.6f} 17.000000 {i * 0.02:.6f} {seed + i % 7:.6f} {i % 11:.6f} {i % 13:.6f}\n"
        for i in range(frames)
    )
    return (head + rows).encode()


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class FaultServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, root: Path) -> None:
        super().__init__(("127.0.0.1", 0), FaultHandler)
        self.root = root
        self.faults: dict[str, list[str]] = {}  # url path -> fault per successive request ("" = serve normally)
        self.no_range: set[str] = set()  # paths served as if Range were unsupported (always 200)
        self.log: list[tuple[str, str | None]] = []  # (path, Range header) of every request
        self.release = threading.Event()  # wakes "slow" handlers at teardown

    def url(self, path: str) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}{path}"


class FaultHandler(BaseHTTPRequestHandler):
    server: FaultServer

    def log_message(self, format: str, *args: object) -> None:  # quiet
        pass

    def do_GET(self) -> None:  # noqa: N802
        srv = self.server
        rng = self.headers.get("Range")
        srv.log.append((self.path, rng))
        queue = srv.faults.get(self.path, [])
        fault = queue.pop(0) if queue else ""
        if fault in ("500", "503", "403"):
            self.send_error(int(fault))
            return
        if fault == "slow":
            srv.release.wait(3.0)  # far beyond the client's timeout, bounded
            return
        if fault == "html":
            body = b"<!DOCTYPE html>\n<html><body><h1>Rate limit exceeded</h1></body></html>\n"
            self._send(200, body, {"Content-Type": "text/html"})
            return
        file = srv.root / self.path.lstrip("/")
        if not file.is_file():
            self.send_error(404, "Not Found")
            return
        data = file.read_bytes()
        status, start, headers = 200, 0, {"Accept-Ranges": "bytes"}
        if rng and self.path not in srv.no_range:
            start = int(rng.removeprefix("bytes=").rstrip("-"))
            if start >= len(data):
                self._send(416, b"", {"Content-Range": f"bytes */{len(data)}"})
                return
            status = 206
            headers["Content-Range"] = f"bytes {start}-{len(data) - 1}/{len(data)}"
        body = data[start:]
        if fault == "drop":  # promise the whole body, send half, hang up
            self._send(status, body[: len(body) // 2], headers, length=len(body))
            self.close_connection = True
            return
        if fault == "stall":  # headers and a little body, then silence
            self._send(status, body[:1000], headers, length=len(body))
            srv.release.wait(3.0)
            return
        self._send(status, body, headers)

    def _send(self, status: int, body: bytes, headers: dict[str, str], length: int | None = None) -> None:
        self.send_response(status)
        for k, v in headers.items():
            self.send_header(k, v)
        self.send_header("Content-Length", str(len(body) if length is None else length))
        self.end_headers()
        self.wfile.write(body)
        self.wfile.flush()


@pytest.fixture()
def server(tmp_path: Path) -> Iterator[FaultServer]:
    root = tmp_path / "www"
    root.mkdir()
    srv = FaultServer(root)
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        yield srv
    finally:
        srv.release.set()
        srv.shutdown()
        srv.server_close()
        thread.join(5)


def publish(srv: FaultServer, rel: str, data: bytes) -> str:
    path = srv.root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return srv.url("/" + rel)


def assert_nothing_at(dest: Path) -> None:
    assert not dest.exists()
    assert not dest.with_suffix(dest.suffix + ".part").exists()


BIG = make_bvh(1500)  # ~100 KB: more than one read chunk


# --- fetch ---------------------------------------------------------------------------------------------------


def test_plain_fetch(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "007/07_01.bvh", BIG)
    dest = tmp_path / "out" / "07_01.bvh"
    res = fetch(url, dest, retries=0, timeout=2.0, backoff=0.01, progress=True)
    assert dest.read_bytes() == BIG
    assert (res.path, res.sha256, res.size, res.resumed) == (dest, sha(BIG), len(BIG), False)
    assert not dest.with_suffix(".bvh.part").exists()
    assert server.log == [("/007/07_01.bvh", None)]


def test_drop_then_resume_across_runs(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["drop"]
    dest = tmp_path / "x.bvh"
    part = tmp_path / "x.bvh.part"
    with pytest.raises(DownloadError, match=r"truncated: got \d+ of \d+ bytes"):
        fetch(url, dest, retries=0, **FAST)
    assert not dest.exists()  # never a partial file at dest
    half = len(BIG) // 2
    assert part.read_bytes() == BIG[:half]
    res = fetch(url, dest, retries=0, **FAST)
    assert server.log[-1] == ("/x.bvh", f"bytes={half}-")
    assert res.resumed and res.sha256 == sha(BIG) and res.size == len(BIG)
    assert dest.read_bytes() == BIG
    assert not part.exists()


def test_drop_then_resume_within_retries(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["drop", "drop"]
    res = fetch(url, tmp_path / "x.bvh", retries=3, **FAST)
    half = len(BIG) // 2
    ranges = [r for _, r in server.log]
    assert ranges == [None, f"bytes={half}-", f"bytes={half + (len(BIG) - half) // 2}-"]
    assert res.resumed and (tmp_path / "x.bvh").read_bytes() == BIG


def test_server_ignoring_range_restarts_from_zero(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.no_range.add("/x.bvh")
    dest = tmp_path / "x.bvh"
    dest.with_suffix(".bvh.part").write_bytes(BIG[:5000])
    res = fetch(url, dest, retries=0, **FAST)
    assert server.log == [("/x.bvh", "bytes=5000-")]  # asked to resume, got a 200 with the whole body
    assert not res.resumed and dest.read_bytes() == BIG and res.sha256 == sha(BIG)


def test_complete_or_stale_part_on_416(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    dest = tmp_path / "x.bvh"
    dest.with_suffix(".bvh.part").write_bytes(BIG)  # already complete: 416 with the same total
    assert fetch(url, dest, retries=0, **FAST).sha256 == sha(BIG)
    assert dest.read_bytes() == BIG
    dest.unlink()
    dest.with_suffix(".bvh.part").write_bytes(BIG + b"junk")  # longer than the file: stale, start over
    res = fetch(url, dest, retries=0, **FAST)
    assert [r for _, r in server.log[-2:]] == [f"bytes={len(BIG) + 4}-", None]
    assert res.sha256 == sha(BIG) and dest.read_bytes() == BIG


def test_500_then_success(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["500", "503"]
    res = fetch(url, tmp_path / "x.bvh", retries=2, **FAST)
    assert len(server.log) == 3 and res.sha256 == sha(BIG)


def test_5xx_exhausts_retries(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["500"] * 10
    with pytest.raises(DownloadError, match=r"after 3 attempt\(s\).*HTTP 500"):
        fetch(url, tmp_path / "x.bvh", retries=2, **FAST)
    assert len(server.log) == 3
    assert_nothing_at(tmp_path / "x.bvh")


@pytest.mark.parametrize("code", [404, 403])
def test_4xx_fails_at_once(server: FaultServer, tmp_path: Path, code: int) -> None:
    if code == 403:
        publish(server, "x.bvh", BIG)
        server.faults["/x.bvh"] = ["403"]
    url = server.url("/x.bvh")
    dest = tmp_path / "x.bvh"
    dest.with_suffix(".bvh.part").write_bytes(BIG[:100])  # a stale .part must not survive either
    with pytest.raises(DownloadError, match=rf"{url}: HTTP {code}") as info:
        fetch(url, dest, retries=4, **FAST)
    assert info.value.status == code and info.value.url == url
    assert len(server.log) == 1  # no retry
    assert_nothing_at(dest)


def test_html_page_rejected(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["html"]
    with pytest.raises(DownloadError, match=r"x\.bvh is not a BVH file: got an HTML/XML page starting '<!DOCTYPE"):
        fetch(url, tmp_path / "x.bvh", retries=3, **FAST)
    assert len(server.log) == 1
    assert_nothing_at(tmp_path / "x.bvh")


def test_non_bvh_text_rejected_and_bom_accepted(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "a.bvh", b"MOTION\nFrames: 1\n" + b"0 " * 100)
    with pytest.raises(DownloadError, match=r"content starting 'MOTION.*not 'HIERARCHY'"):
        fetch(url, tmp_path / "a.bvh", retries=0, **FAST)
    assert_nothing_at(tmp_path / "a.bvh")
    with_bom = b"\xef\xbb\xbf\r\n  " + BIG
    url = publish(server, "b.bvh", with_bom)
    assert fetch(url, tmp_path / "b.bvh", retries=0, **FAST).sha256 == sha(with_bom)
    url = publish(server, "empty.bvh", b"")
    with pytest.raises(DownloadError, match="empty body"):
        fetch(url, tmp_path / "empty.bvh", retries=0, **FAST)
    assert_nothing_at(tmp_path / "empty.bvh")


def test_slow_server_times_out(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["slow", "slow"]
    t0 = time.monotonic()
    with pytest.raises(DownloadError, match=r"timed out \(no data for 0\.5 s\).*2 attempt") as info:
        fetch(url, tmp_path / "x.bvh", timeout=0.5, retries=1, backoff=0.01, progress=False)
    assert not isinstance(info.value, SourceUnreachableError)
    assert time.monotonic() - t0 < 2.5
    assert_nothing_at(tmp_path / "x.bvh")


def test_stalled_body_times_out_and_keeps_part_for_resume(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["stall"]
    dest = tmp_path / "x.bvh"
    with pytest.raises(DownloadError, match=r"read stalled for 0\.5 s after 1000 bytes"):
        fetch(url, dest, timeout=0.5, retries=0, backoff=0.01, progress=False)
    assert not dest.exists() and dest.with_suffix(".bvh.part").stat().st_size == 1000
    res = fetch(url, dest, retries=0, **FAST)
    assert server.log[-1][1] == "bytes=1000-" and res.resumed and dest.read_bytes() == BIG


def test_expected_sha_mismatch(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    with pytest.raises(DownloadError, match=rf"expected {'0' * 64}, got {sha(BIG)}"):
        fetch(url, tmp_path / "x.bvh", retries=0, expected_sha256="0" * 64, **FAST)
    assert_nothing_at(tmp_path / "x.bvh")


def test_existing_dest_survives_failed_fetch(server: FaultServer, tmp_path: Path) -> None:
    url = publish(server, "x.bvh", BIG)
    server.faults["/x.bvh"] = ["html"]
    dest = tmp_path / "x.bvh"
    dest.write_bytes(b"HIERARCHY old")
    with pytest.raises(DownloadError):
        fetch(url, dest, retries=0, **FAST)
    assert dest.read_bytes() == b"HIERARCHY old"


def test_unreachable_host(tmp_path: Path) -> None:
    port = closed_port()
    with pytest.raises(SourceUnreachableError, match=r"could not reach .* after 2 attempt\(s\): cannot connect"):
        fetch(f"http://127.0.0.1:{port}/x.bvh", tmp_path / "x.bvh", retries=1, **FAST)
    assert_nothing_at(tmp_path / "x.bvh")


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- sources -------------------------------------------------------------------------------------------------


def test_resolve_default_source() -> None:
    base = "https://raw.githubusercontent.com/una-dinosauria/cmu-mocap/master/data/"
    assert resolve_source(DEFAULT_SOURCE, "07_01") == base + "007/07_01.bvh"
    assert resolve_source(DEFAULT_SOURCE, "7_1") == base + "007/07_01.bvh"
    assert resolve_source(DEFAULT_SOURCE, "137_16") == base + "137/137_16.bvh"
    with pytest.raises(DownloadError, match="bad download.source template"):
        resolve_source("https://x/{subj}/{trial}.bvh", "07_01")


def mirror(tmp_path: Path) -> tuple[Path, bytes, bytes]:
    root = tmp_path / "mirror"
    a, b = make_bvh(300, seed=1), make_bvh(200, seed=2)
    (root / "007").mkdir(parents=True)
    (root / "007" / "07_01.bvh").write_bytes(a)  # nested {subject:03d}/{trial}.bvh
    (root / "137_16.bvh").write_bytes(b)  # flat {trial}.bvh
    (root / "008").mkdir()
    (root / "008" / "08_01.bvh").write_bytes(b"<html>not found</html>")
    return root, a, b


def test_local_mirror_folder(tmp_path: Path) -> None:
    root, a, b = mirror(tmp_path)
    out, lock = tmp_path / "out", tmp_path / "cmu.lock.json"
    rows = download_trials(["07_01", "137_16", "08_01", "09_01"], str(root), out, lock, on_bad_input="skip")
    assert [(r["trial"], r["status"]) for r in rows] == [
        ("07_01", "fetched"), ("137_16", "fetched"), ("08_01", "rejected"), ("09_01", "rejected")]
    assert (out / "07_01.bvh").read_bytes() == a and (out / "137_16.bvh").read_bytes() == b
    assert rows[0]["sha256"] == sha(a) and rows[1]["size"] == len(b)
    assert "not a BVH file" in rows[2]["reason"] and "HTML" in rows[2]["reason"]
    assert "not found in the local mirror" in rows[3]["reason"] and "009/09_01.bvh" in rows[3]["reason"]
    assert_nothing_at(out / "08_01.bvh")
    entries = read_lock(lock)
    assert sorted(entries) == ["07_01", "137_16"]
    assert entries["07_01"]["url"] == (root / "007" / "07_01.bvh").resolve().as_uri()


def test_file_url_template_and_copy_local(tmp_path: Path) -> None:
    root, a, _ = mirror(tmp_path)
    template = root.resolve().as_uri() + "/{subject:03d}/{trial}.bvh"
    rows = download_trials(["7_1"], template, tmp_path / "out", tmp_path / "lock.json", progress=False)
    assert rows[0]["trial"] == "07_01" and rows[0]["status"] == "fetched" and rows[0]["sha256"] == sha(a)
    assert (tmp_path / "out" / "07_01.bvh").read_bytes() == a
    res = copy_local(root / "007" / "07_01.bvh", tmp_path / "c.bvh", expected_sha256=sha(a))
    assert res.size == len(a) and not res.resumed
    with pytest.raises(DownloadError, match="sha256 mismatch"):
        copy_local(root / "007" / "07_01.bvh", tmp_path / "d.bvh", expected_sha256="f" * 64)
    assert_nothing_at(tmp_path / "d.bvh")


def test_missing_mirror_folder(tmp_path: Path) -> None:
    with pytest.raises(DownloadError, match=r"download.source folder .*nope does not exist"):
        download_trials(["07_01"], str(tmp_path / "nope"), tmp_path / "o", tmp_path / "l.json", on_bad_input="skip")


# --- download_trials + lock ----------------------------------------------------------------------------------


def test_lock_verifies_and_catches_changes(server: FaultServer, tmp_path: Path) -> None:
    a, b = make_bvh(400, seed=3), make_bvh(500, seed=4)
    publish(server, "007/07_01.bvh", a)
    publish(server, "137/137_16.bvh", b)
    source = server.url("/{subject:03d}/{trial}.bvh")
    out, lock = tmp_path / "cmu", tmp_path / "cmu.lock.json"
    rows = download_trials(["07_01", "137_16"], source, out, lock, **FAST)
    assert [r["status"] for r in rows] == ["fetched", "fetched"]
    text = lock.read_text()
    data = json.loads(text)
    assert list(data) == ["07_01", "137_16"] and list(data["07_01"]) == ["fetched_at", "sha256", "size", "url"]
    assert data["07_01"]["sha256"] == sha(a) and data["137_16"]["size"] == len(b)
    assert data["07_01"]["url"] == server.url("/007/07_01.bvh")
    assert not list(tmp_path.glob("*tmp*"))  # atomic write leaves no temp file

    n = len(server.log)
    rows = download_trials(["07_01", "137_16"], source, out, lock, **FAST)
    assert [r["status"] for r in rows] == ["cached", "cached"] and len(server.log) == n  # no network

    f = out / "07_01.bvh"
    changed = bytearray(f.read_bytes())
    changed[-5] ^= 1
    f.write_bytes(bytes(changed))
    with pytest.raises(DownloadError, match="07_01 changed since it was locked") as info:
        download_trials(["07_01"], source, out, lock, **FAST)
    msg = str(info.value)
    assert sha(a) in msg and sha(bytes(changed)) in msg and "delete the file to re-download" in msg
    skipped = download_trials(["07_01"], source, out, lock, on_bad_input="skip", **FAST)
    assert skipped[0]["status"] == "rejected" and sha(a) in skipped[0]["reason"]

    f.unlink()  # locked but missing: re-fetched and must match the lock
    assert download_trials(["07_01"], source, out, lock, **FAST)[0]["status"] == "fetched"
    assert f.read_bytes() == a

    f.unlink()
    publish(server, "007/07_01.bvh", make_bvh(400, seed=9))  # upstream changed
    with pytest.raises(DownloadError, match=rf"07_01.*expected {sha(a)}, got "):
        download_trials(["07_01"], source, out, lock, **FAST)
    assert_nothing_at(f)
    assert read_lock(lock)["07_01"]["sha256"] == sha(a)


def test_skip_reports_rejected_trials(server: FaultServer, tmp_path: Path) -> None:
    publish(server, "007/07_01.bvh", BIG)
    server.faults["/008/08_01.bvh"] = ["html"]
    publish(server, "008/08_01.bvh", BIG)
    source = server.url("/{subject:03d}/{trial}.bvh")
    rows = download_trials(["07_01", "08_01", "99_99", "walk"], source, tmp_path / "o", tmp_path / "l.json",
                           on_bad_input="skip", retries=0, **FAST)
    assert [(r["trial"], r["status"]) for r in rows] == [
        ("07_01", "fetched"), ("08_01", "rejected"), ("99_99", "rejected"), ("walk", "rejected")]
    assert "HTML" in rows[1]["reason"] and "HTTP 404" in rows[2]["reason"] and "invalid CMU trial" in rows[3]["reason"]
    with pytest.raises(DownloadError, match=r"CMU trial 99_99: .*HTTP 404"):
        download_trials(["99_99"], source, tmp_path / "o", tmp_path / "l.json", retries=0, **FAST)


def test_offline_error_names_config_key(tmp_path: Path) -> None:
    source = f"http://127.0.0.1:{closed_port()}/data/{{subject:03d}}/{{trial}}.bvh"
    for mode in ("fail", "skip"):  # an unreachable source is never a per-trial rejection
        with pytest.raises(SourceUnreachableError) as info:
            download_trials(["07_01", "08_01"], source, tmp_path / "o", tmp_path / "l.json",
                            on_bad_input=mode, retries=1, **FAST)
        msg = str(info.value)
        assert "could not be reached" in msg and "`download.source`" in msg
        assert "bvh_dir" in msg and "synthetic" in msg and "07_01" in msg
    assert not (tmp_path / "l.json").exists() and not list((tmp_path / "o").iterdir())


# --- cmu_index -----------------------------------------------------------------------------------------------


def test_trial_ids() -> None:
    assert format_trial_id(7, 1) == "07_01" and format_trial_id(137, 16) == "137_16"
    assert parse_trial_id("07_01") == (7, 1) and parse_trial_id("007_1") == (7, 1)
    for bad in ("walk", "07-01", "0_1", ""):
        with pytest.raises(CmuIndexError, match="invalid CMU trial id"):
            parse_trial_id(bad)


def test_cmu_index_real_csv(shared_mocap: Path) -> None:
    idx = load_cmu_index(shared_mocap / "cmu" / "index" / "CMU_data.csv")
    assert len(idx) == 2435
    assert idx["12_01"].fps == 120.0 and idx["12_01"].description == "walk"
    assert idx["137_16"].description == "Drunk Walk" and idx["137_16"].trial_id == "137_16"
    assert capture_fps("12_01", idx) == 120.0 and capture_fps("60_01", idx) == 60.0
    assert capture_fps("136_19", idx) == 60.0 and capture_fps("136_20", idx) == 120.0
    assert sum(t.fps == 60.0 for t in idx.values()) == 326
    # the built-in table agrees with the CSV for every trial outside subject 136
    assert all(capture_fps(tid) == t.fps for tid, t in idx.items() if t.subject != 136)
    text = parse_index_text(shared_mocap / "cmu" / "index" / "cmu-mocap-index-text.EXCERPT.txt")
    assert len(text) == 297 and text["02_03"].description == "run/jog" and text["02_03"].fps is None
    assert all(idx[k].description == v.description for k, v in text.items())
    assert capture_fps("137_16", text) == 120.0  # no rate in the text index: built-in table


def test_cmu_index_inline_csv(tmp_path: Path) -> None:
    csv_path = tmp_path / "CMU_data.csv"
    csv_path.write_text(
        '\ufeff"Subject","Trial #","Motion Description","framerate","Frames 60fps","Status","Worked on by"\n'
        '7,1,"walk",120,,,\n'
        '60,3,"salsa dance",60,,,\n'
        '136,19,"Motorcycle",60,,,\n'
        '137,16,"Drunk Walk",120,,,\n', encoding="utf-8")
    idx = load_cmu_index(csv_path)
    assert sorted(idx) == ["07_01", "136_19", "137_16", "60_03"]
    assert idx["07_01"].subject == 7 and idx["07_01"].trial == 1 and idx["07_01"].fps == 120.0
    assert capture_fps("136_19", idx) == 60.0
    with pytest.raises(CmuIndexError, match="CMU index CSV .*config"):
        capture_fps("136_19")
    assert capture_fps("60_03") == 60.0 and capture_fps("07_01") == 120.0

    csv_path.write_text('"Subject","Trial #","Motion Description"\n7,1,"walk"\n')
    with pytest.raises(CmuIndexError, match=r"CMU_data.csv:1: .*lacks column.*framerate"):
        load_cmu_index(csv_path)
    csv_path.write_text('"Subject","Trial #","Motion Description","framerate"\n7,1,"walk",120\n7,2,"x",fast\n')
    with pytest.raises(CmuIndexError, match=r"CMU_data.csv:3: bad Subject/Trial #/framerate"):
        load_cmu_index(csv_path)
    txt = tmp_path / "index.txt"
    txt.write_text("Subject #7 (walk)\n\n07_01\twalk\n07_04\tslow walk\n[...]\n")
    assert {k: v.description for k, v in parse_index_text(txt).items()} == {"07_01": "walk", "07_04": "slow walk"}


@pytest.mark.parametrize(
    ("description", "subject", "expected"),
    [
        ("walk", None, ("walk", "neutral")),
        ("run/jog", None, ("run", "neutral")),
        ("run", None, ("run", "neutral")),
        ("RunningStraight CleanedGRS", None, ("run", "neutral")),
        ("Walk to Run", None, ("walk", "neutral")),
        ("playground - forward jumps, turn around", None, ("other", "neutral")),
        ("ZombieWalk", None, ("walk", "zombie")),
        ("zombie march (2 subjects - subject A)", None, ("walk", "zombie")),
        ("DrunkWalk", None, ("walk", "drunk")),
        ("DepressedWalk", None, ("walk", "depressed")),
        ("Old Man Walk", None, ("walk", "old")),
        ("Sexy Lady Walk", None, ("walk", "sexy")),
        ("Normal Walk", None, ("walk", "neutral")),
        ("Old Man Coffee Mug", None, ("other", "old")),
        ("Elderlyman", 142, ("walk", "old")),
        ("Sneaky", 142, ("walk", "sneaky")),
        ("Singing in the rain jump", 142, ("other", "neutral")),
        ("moonwalk", None, ("other", "neutral")),
        ("", None, ("other", "neutral")),
    ],
)
def test_label_for(description: str, subject: int | None, expected: tuple[str, str]) -> None:
    assert label_for(description, subject=subject) == expected


def test_real_mb2010_folder_as_flat_mirror(shared_mocap: Path, shared_manifest: list[dict[str, str]],
                                           tmp_path: Path) -> None:
    want = {r["relpath"]: r for r in shared_manifest}["cmu/mb2010/12_01.bvh"]
    rows = download_trials(["12_01"], str(shared_mocap / "cmu" / "mb2010"), tmp_path / "o", tmp_path / "l.json")
    assert rows[0]["status"] == "fetched"
    assert rows[0]["sha256"] == want["sha256"] and rows[0]["size"] == int(want["size_bytes"]) == 394263
