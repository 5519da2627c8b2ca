"""Download against a real local HTTP server with injected faults and local mirrors, plus the CMU index."""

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

from reslgan.common.logs import log_to
from reslgan.data.cmu_index import CmuIndexError, capture_fps, format_trial_id, load_cmu_index, parse_trial_id
from reslgan.data.download import (
    DEFAULT_SOURCE,
    DownloadError,
    SourceUnreachableError,
    download_trials,
    read_lock,
    resolve_source,
)

FAST = {"timeout": 2.0, "progress": False}


def make_bvh(frames: int, seed: int = 0) -> bytes:
    """A small but valid-looking BVH (~40 B per frame)."""
    head = (
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation Xrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\n"
        f"MOTION\nFrames: {frames}\nFrame Time: .0083333\n"
    )
    rows = "".join(f"{i * 0.01 + seed:.6f} 17 {i * 0.02:.6f} {seed + i % 7} {i % 11} {i % 13}\n" for i in range(frames))
    return (head + rows).encode()


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


BIG = make_bvh(3000)  # ~120 KB: several 64 KiB chunks


class FaultServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, root: Path) -> None:
        super().__init__(("127.0.0.1", 0), FaultHandler)
        self.root = root
        self.faults: dict[str, list[str]] = {}  # url path -> fault per successive request ("" = serve normally)
        self.log: list[str] = []  # path of every request
        self.release = threading.Event()  # wakes "slow"/"stall" handlers at teardown

    def url(self, path: str) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}{path}"


class FaultHandler(BaseHTTPRequestHandler):
    server: FaultServer

    def log_message(self, format: str, *args: object) -> None:  # quiet
        pass

    def do_GET(self) -> None:  # noqa: N802
        srv = self.server
        srv.log.append(self.path)
        queue = srv.faults.get(self.path, [])
        fault = queue.pop(0) if queue else ""
        if fault == "500":
            self.send_error(500)
            return
        if fault == "slow":  # accept, never answer
            srv.release.wait(3.0)
            return
        if fault == "html":
            self._send(b"<!DOCTYPE html>\n<html><body><h1>Rate limit exceeded</h1></body></html>\n")
            return
        file = srv.root / self.path.lstrip("/")
        if not file.is_file():
            self.send_error(404, "Not Found")
            return
        data = file.read_bytes()
        if fault == "drop":  # promise the whole body, send half, hang up
            self._send(data[: len(data) // 2], length=len(data))
            self.close_connection = True
        elif fault == "stall":  # headers and a little body, then silence
            self._send(data[:1000], length=len(data))
            srv.release.wait(3.0)
        else:
            self._send(data)

    def _send(self, body: bytes, length: int | None = None) -> None:
        self.send_response(200)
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


def publish(srv: FaultServer, trial: str, data: bytes) -> None:
    path = srv.root / f"{parse_trial_id(trial)[0]:03d}" / f"{trial}.bvh"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def source(srv: FaultServer) -> str:
    return srv.url("/{subject:03d}/{trial}.bvh")


def assert_nothing_left(out: Path) -> None:
    """No file under any name in the output folder (final, pooch's temporary or staging)."""
    assert [p for p in out.rglob("*") if p.is_file()] == []


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- HTTP ----------------------------------------------------------------------------------------------------


def test_fetch_lock_then_cached(server: FaultServer, tmp_path: Path) -> None:
    a, b = make_bvh(400, seed=3), BIG
    publish(server, "07_01", a)
    publish(server, "137_16", b)
    out, lock = tmp_path / "cmu", tmp_path / "download.lock"
    rows = download_trials(["7_1", "137_16"], source(server), out, lock, timeout=2.0, progress=True)
    assert [(r["trial"], r["status"], r["sha256"], r["size"]) for r in rows] == [
        ("07_01", "fetched", sha(a), len(a)), ("137_16", "fetched", sha(b), len(b))]
    assert (out / "07_01.bvh").read_bytes() == a and (out / "137_16.bvh").read_bytes() == b
    assert sorted(p.name for p in out.iterdir()) == ["07_01.bvh", "137_16.bvh"]  # no temporary or staging left
    data = json.loads(lock.read_text())
    assert list(data) == ["07_01", "137_16"] and list(data["07_01"]) == ["fetched_at", "sha256", "size", "url"]
    assert data["07_01"]["sha256"] == sha(a) and data["137_16"]["size"] == len(b)
    assert data["07_01"]["url"] == server.url("/007/07_01.bvh")
    assert server.log == ["/007/07_01.bvh", "/137/137_16.bvh"]

    rows = download_trials(["07_01", "137_16"], source(server), out, lock, **FAST)
    assert [r["status"] for r in rows] == ["cached", "cached"] and len(server.log) == 2  # no network


@pytest.mark.parametrize("fault", ["drop", "500"])
def test_transient_fault_is_retried(server: FaultServer, tmp_path: Path, fault: str) -> None:
    publish(server, "07_01", BIG)
    server.faults["/007/07_01.bvh"] = [fault]
    rows = download_trials(["07_01"], source(server), tmp_path / "o", tmp_path / "l", retries=1, **FAST)
    assert rows[0]["status"] == "fetched" and rows[0]["sha256"] == sha(BIG)
    assert (tmp_path / "o" / "07_01.bvh").read_bytes() == BIG and len(server.log) == 2


@pytest.mark.parametrize(("fault", "reason"), [("drop", "IncompleteRead"), ("500", "500 Server Error")])
def test_transient_fault_without_retries_fails(server: FaultServer, tmp_path: Path, fault: str, reason: str) -> None:
    publish(server, "07_01", BIG)
    server.faults["/007/07_01.bvh"] = [fault]
    failed = rf"^CMU trial 07_01: http://.*/007/07_01\.bvh: download failed after 1 attempt\(s\): .*{reason}"
    with pytest.raises(DownloadError, match=failed):
        download_trials(["07_01"], source(server), tmp_path / "o", tmp_path / "l", retries=0, **FAST)
    assert_nothing_left(tmp_path / "o")
    assert not (tmp_path / "l").exists()


def test_404_fails_at_once_naming_the_trial(server: FaultServer, tmp_path: Path) -> None:
    with pytest.raises(DownloadError, match=r"^CMU trial 99_99: http://.*/099/99_99\.bvh: HTTP 404 Not Found$") as info:
        download_trials(["99_99"], source(server), tmp_path / "o", tmp_path / "l", retries=4, **FAST)
    assert info.value.status == 404 and not isinstance(info.value, SourceUnreachableError)
    assert server.log == ["/099/99_99.bvh"]  # no retry
    assert_nothing_left(tmp_path / "o")


def test_html_body_rejected_and_old_file_kept(server: FaultServer, tmp_path: Path) -> None:
    publish(server, "07_01", BIG)
    publish(server, "08_01", BIG)
    server.faults["/008/08_01.bvh"] = ["html"]
    out = tmp_path / "o"
    out.mkdir()
    (out / "08_01.bvh").write_bytes(b"HIERARCHY old")  # not in the lock: fetched again, kept when that fails
    rows = download_trials(["07_01", "08_01", "walk"], source(server), out, tmp_path / "l", on_bad_input="skip",
                           retries=3, **FAST)  # fmt: skip
    assert [(r["trial"], r["status"]) for r in rows] == [
        ("07_01", "fetched"), ("08_01", "rejected"), ("walk", "rejected")]
    assert rows[1]["reason"] == (f"{server.url('/008/08_01.bvh')} is not a BVH file: got an HTML/XML page starting "
                                 "'<!DOCTYPE html>\\n<html><body><h1>Rate limit exceeded</h1></bo'")
    assert rows[2]["reason"].startswith("invalid CMU trial id 'walk'")
    assert server.log.count("/008/08_01.bvh") == 1  # not retried
    assert (out / "08_01.bvh").read_bytes() == b"HIERARCHY old"
    assert sorted(p.name for p in out.iterdir()) == ["07_01.bvh", "08_01.bvh"]
    assert list(read_lock(tmp_path / "l")) == ["07_01"]


@pytest.mark.parametrize("fault", ["slow", "stall"])
def test_slow_server_times_out(server: FaultServer, tmp_path: Path, fault: str) -> None:
    publish(server, "07_01", BIG)
    server.faults["/007/07_01.bvh"] = [fault]
    t0 = time.monotonic()
    with pytest.raises(DownloadError, match=r"07_01\.bvh: timed out \(no data for 0\.5 s\) after 1 attempt") as info:
        download_trials(["07_01"], source(server), tmp_path / "o", tmp_path / "l", timeout=0.5, retries=0,
                        progress=False)  # fmt: skip
    assert not isinstance(info.value, SourceUnreachableError)
    assert time.monotonic() - t0 < 2.5
    assert_nothing_left(tmp_path / "o")


def test_lock_catches_changed_files(server: FaultServer, tmp_path: Path) -> None:
    a = make_bvh(400, seed=3)
    publish(server, "07_01", a)
    out, lock = tmp_path / "cmu", tmp_path / "download.lock"
    download_trials(["07_01"], source(server), out, lock, **FAST)
    f = out / "07_01.bvh"
    changed = bytearray(a)
    changed[-5] ^= 1
    f.write_bytes(bytes(changed))
    with pytest.raises(DownloadError, match="07_01 changed since it was locked") as info:
        download_trials(["07_01"], source(server), out, lock, **FAST)
    assert f"expected sha256 {sha(a)} ({len(a)} B), found {sha(bytes(changed))} ({len(a)} B)" in str(info.value)
    skipped = download_trials(["07_01"], source(server), out, lock, on_bad_input="skip", **FAST)
    assert skipped[0]["status"] == "rejected" and sha(a) in skipped[0]["reason"]

    f.unlink()  # locked but missing: fetched again and must match the lock
    assert download_trials(["07_01"], source(server), out, lock, **FAST)[0]["status"] == "fetched"
    assert f.read_bytes() == a

    f.unlink()
    new = make_bvh(400, seed=9)
    publish(server, "07_01", new)  # upstream changed
    with pytest.raises(DownloadError, match=rf"CMU trial 07_01: .* does not match the lock: .*expected {sha(a)} "
                                            rf"but got {sha(new)}"):  # fmt: skip
        download_trials(["07_01"], source(server), out, lock, retries=0, **FAST)
    assert_nothing_left(out)
    assert read_lock(lock)["07_01"]["sha256"] == sha(a)


def test_unreachable_source_is_one_error_line_naming_the_config_key(tmp_path: Path, capsys) -> None:
    port = closed_port()
    src = f"http://127.0.0.1:{port}/data/{{subject:03d}}/{{trial}}.bvh"
    for mode in ("fail", "skip"):  # an unreachable source is never a per-trial rejection
        with pytest.raises(SourceUnreachableError) as info:
            download_trials(["07_01", "08_01"], src, tmp_path / "o", tmp_path / "l", on_bad_input=mode, retries=1,
                            **FAST)  # fmt: skip
        msg = str(info.value)
        assert msg.startswith(f"download source {src!r} could not be reached for CMU trial 07_01: could not reach ")
        assert (f"could not reach http://127.0.0.1:{port}/data/007/07_01.bvh after 2 attempt(s): cannot connect: "
                "[Errno 111] Connection refused. If you are offline") in msg
        assert "`download.source`" in msg and "`source: bvh_dir`" in msg and "`source: synthetic`" in msg
    assert not (tmp_path / "l").exists() and not list((tmp_path / "o").iterdir())

    capsys.readouterr()
    with pytest.raises(SystemExit) as done, log_to(tmp_path / "download.log"):
        download_trials(["07_01"], src, tmp_path / "o", tmp_path / "l", retries=0, **FAST)
    err = capsys.readouterr().err.splitlines()
    assert done.value.code == 1 and len(err) == 2  # pooch's "Downloading ..." line, then ours
    assert err[0].startswith("Downloading file '07_01.bvh' from 'http://127.0.0.1:")
    assert err[1].startswith("error: download source") and "`download.source`" in err[1]
    log = (tmp_path / "download.log").read_text()
    assert "Traceback (most recent call last)" in log and "SourceUnreachableError" in log
    assert log.endswith(err[1] + "\n")


# --- local mirrors -------------------------------------------------------------------------------------------


def test_resolve_default_source() -> None:
    base = "https://raw.githubusercontent.com/una-dinosauria/cmu-mocap/master/data/"
    assert resolve_source(DEFAULT_SOURCE, "07_01") == base + "007/07_01.bvh"
    assert resolve_source(DEFAULT_SOURCE, "7_1") == base + "007/07_01.bvh"
    assert resolve_source(DEFAULT_SOURCE, "137_16") == base + "137/137_16.bvh"
    with pytest.raises(DownloadError, match="bad download.source template"):
        resolve_source("https://x/{subj}/{trial}.bvh", "07_01")


def test_local_mirror_folder(tmp_path: Path) -> None:
    root = tmp_path / "mirror"
    a, b, bom = make_bvh(300, seed=1), make_bvh(200, seed=2), b"\xef\xbb\xbf\r\n  " + make_bvh(10)
    files = {"007/07_01.bvh": a, "137_16.bvh": b, "008/08_01.bvh": b"<html>not found</html>",
             "10_01.bvh": b"MOTION\nFrames: 1\n" + b"0 " * 100, "11_01.bvh": b"", "012/12_01.bvh": bom}
    for rel, data in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(data)
    out, lock = tmp_path / "out", tmp_path / "download.lock"
    trials = ["07_01", "137_16", "08_01", "09_01", "10_01", "11_01", "12_01"]
    rows = download_trials(trials, str(root), out, lock, on_bad_input="skip")
    assert [r["status"] for r in rows] == ["fetched", "fetched", "rejected", "rejected", "rejected", "rejected",
                                           "fetched"]  # fmt: skip
    assert (out / "07_01.bvh").read_bytes() == a and (out / "137_16.bvh").read_bytes() == b
    assert (out / "12_01.bvh").read_bytes() == bom and rows[6]["sha256"] == sha(bom)
    assert rows[0]["sha256"] == sha(a) and rows[1]["size"] == len(b)
    assert rows[2]["reason"] == (f"{root}/008/08_01.bvh is not a BVH file: got an HTML/XML page starting "
                                 "'<html>not found</html>'")
    assert rows[3]["reason"] == f"{root}/009/09_01.bvh: not found in the local mirror"
    assert rows[4]["reason"].endswith("is not a BVH file: got content starting 'MOTION\\nFrames: 1\\n0 0 0 0 0 0 0 0 0 "
                                      "0 0 0 0 0 0 0 0 0 0 0 0 0', not 'HIERARCHY'")
    assert rows[5]["reason"].endswith("11_01.bvh is not a BVH file: got an empty body")
    assert sorted(p.name for p in out.iterdir()) == ["07_01.bvh", "12_01.bvh", "137_16.bvh"]
    entries = read_lock(lock)
    assert sorted(entries) == ["07_01", "12_01", "137_16"]
    assert entries["07_01"]["url"] == (root / "007" / "07_01.bvh").resolve().as_uri()

    (out / "07_01.bvh").unlink()  # locked, re-copied from a mirror whose file changed
    (root / "007" / "07_01.bvh").write_bytes(b)
    with pytest.raises(DownloadError, match=rf"07_01\.bvh: sha256 mismatch: expected {sha(a)}, got {sha(b)}"):
        download_trials(["07_01"], str(root), out, lock)
    assert not (out / "07_01.bvh").exists()


def test_file_url_template_and_missing_folder(tmp_path: Path) -> None:
    (tmp_path / "m" / "007").mkdir(parents=True)
    (tmp_path / "m" / "007" / "07_01.bvh").write_bytes(BIG)
    template = (tmp_path / "m").resolve().as_uri() + "/{subject:03d}/{trial}.bvh"
    rows = download_trials(["7_1"], template, tmp_path / "out", tmp_path / "lock", progress=False)
    assert (rows[0]["trial"], rows[0]["status"], rows[0]["sha256"]) == ("07_01", "fetched", sha(BIG))
    assert rows[0]["url"] == template.format(subject=7, trial="07_01")
    assert (tmp_path / "out" / "07_01.bvh").read_bytes() == BIG
    with pytest.raises(DownloadError, match=r"download.source folder .*nope does not exist. If you are offline"):
        download_trials(["07_01"], str(tmp_path / "nope"), tmp_path / "o", tmp_path / "l", on_bad_input="skip")
    with pytest.raises(DownloadError, match=r"unsupported URL scheme 'ftp'"):
        download_trials(["07_01"], "ftp://x/{trial}.bvh", tmp_path / "o", tmp_path / "l")


def test_real_mb2010_folder_as_flat_mirror(shared_mocap: Path, shared_manifest: list[dict[str, str]],
                                           tmp_path: Path) -> None:
    want = {r["relpath"]: r for r in shared_manifest}["cmu/mb2010/12_01.bvh"]
    rows = download_trials(["12_01"], str(shared_mocap / "cmu" / "mb2010"), tmp_path / "o", tmp_path / "l.json")
    assert rows[0]["status"] == "fetched"
    assert rows[0]["sha256"] == want["sha256"] and rows[0]["size"] == int(want["size_bytes"]) == 394263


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


def test_cmu_index_inline_csv(tmp_path: Path) -> None:
    csv_path = tmp_path / "CMU_data.csv"
    csv_path.write_text(
        '\ufeff"Subject","Trial #","Motion Description","framerate","Frames 60fps","Status","Worked on by"\n'
        '7,1,"walk",120,,,\n'
        '60,3,"salsa dance",60,,,\n'
        '136,19,"Motorcycle",60,,,\n'
        '137,16,"Drunk Walk",120,,,\n', encoding="utf-8")  # fmt: skip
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


# --- pinned files of public repositories (source: public) ---------------------------------------------------


def _pinned(srv: FaultServer, files: dict[str, bytes]) -> list[dict]:
    """Publish ``files`` (path -> bytes) at <root>/<owner>/<repo>/<commit>/<path> and return their pinned rows."""
    rows = []
    for k, (path, data) in enumerate(files.items()):
        row = {"path": f"set/{path}", "repo": "owner/repo", "commit": f"{k:040d}", "source_path": f"data/{path}",
               "sha256": sha(data), "size": str(len(data))}  # fmt: skip
        target = srv.root / "owner" / "repo" / row["commit"] / "data" / path
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
        rows.append(row)
    return rows


def test_pinned_files_are_fetched_verified_and_then_cached(server: FaultServer, tmp_path: Path) -> None:
    from reslgan.data.download import download_pinned

    rows = _pinned(server, {"a.bvh": make_bvh(300, seed=1), "b/c.bvh": BIG})
    out = tmp_path / "raw"
    got = download_pinned(rows, server.url(""), out, retries=0, progress=False)
    assert [r["status"] for r in got] == ["fetched", "fetched"]
    assert (out / "set/b/c.bvh").read_bytes() == BIG and got[1]["sha256"] == sha(BIG)
    assert server.log == [f"/owner/repo/{r['commit']}/{r['source_path']}" for r in rows]
    assert [r["status"] for r in download_pinned(rows, server.url(""), out, progress=False)] == ["cached", "cached"]
    assert len(server.log) == 2
    # a file changed on disk since it was pinned is refused, never silently re-fetched
    (out / "set/a.bvh").write_bytes(make_bvh(300, seed=9))
    with pytest.raises(DownloadError, match=r"set/a\.bvh: changed since it was pinned \(owner/repo@000000000000 "
                                            r"data/a\.bvh\): expected sha256 [0-9a-f]{64}, found"):  # fmt: skip
        download_pinned(rows, server.url(""), out, progress=False)


@pytest.mark.parametrize("fault", ["hash", "404", "drop"])
def test_a_bad_pinned_file_stops_the_download_naming_it_and_leaves_nothing(server: FaultServer, tmp_path: Path,
                                                                          fault: str) -> None:  # fmt: skip
    from reslgan.data.download import download_pinned

    rows = _pinned(server, {"a.bvh": BIG})
    url = f"/owner/repo/{rows[0]['commit']}/data/a.bvh"
    if fault == "hash":  # the server's file is not the pinned one
        (server.root / url.lstrip("/")).write_bytes(make_bvh(3000, seed=5))
        match = r"pinned file set/a\.bvh \(owner/repo@000000000000\): .* does not match"
    elif fault == "404":
        (server.root / url.lstrip("/")).unlink()
        match = r"pinned file set/a\.bvh \(owner/repo@000000000000\): .*HTTP 404"
    else:  # the connection drops mid-body on every try
        server.faults[url] = ["drop", "drop"]
        match = r"pinned file set/a\.bvh \(owner/repo@000000000000\): .*download failed after 2 attempt\(s\)"
    out = tmp_path / "raw"
    with pytest.raises(DownloadError, match=match):
        download_pinned(rows, server.url(""), out, retries=1, progress=False)
    assert_nothing_left(out)


def test_a_dropped_connection_is_retried_for_a_pinned_file(server: FaultServer, tmp_path: Path) -> None:
    from reslgan.data.download import download_pinned

    rows = _pinned(server, {"a.bvh": BIG})
    server.faults[f"/owner/repo/{rows[0]['commit']}/data/a.bvh"] = ["drop"]
    got = download_pinned(rows, server.url(""), tmp_path / "raw", retries=1, progress=False)
    assert got[0]["status"] == "fetched" and (tmp_path / "raw/set/a.bvh").read_bytes() == BIG


def test_pinned_files_from_a_local_mirror_folder(tmp_path: Path) -> None:
    from reslgan.data.download import download_pinned, pinned_url

    data = make_bvh(200)
    row = {"path": "x/a.bvh", "repo": "o/r", "commit": "c" * 40, "source_path": "d/a.bvh", "sha256": sha(data),
           "size": str(len(data))}  # fmt: skip
    mirror = tmp_path / "mirror"
    assert pinned_url(str(mirror), row) == str(mirror / "o/r" / ("c" * 40) / "d/a.bvh")
    assert pinned_url("https://host/base/", row) == f"https://host/base/o/r/{'c' * 40}/d/a.bvh"
    (mirror / "o/r" / ("c" * 40) / "d").mkdir(parents=True)
    (mirror / "o/r" / ("c" * 40) / "d/a.bvh").write_bytes(data)
    assert download_pinned([row], str(mirror), tmp_path / "raw")[0]["status"] == "fetched"
    with pytest.raises(DownloadError, match=r"pinned file \.\./a\.bvh: the path leaves the download folder"):
        download_pinned([{**row, "path": "../a.bvh"}], str(mirror), tmp_path / "raw")
    with pytest.raises(DownloadError, match=r"pinned file x/a\.bvh: no sha256 in the table"):
        download_pinned([{**row, "sha256": ""}], str(mirror), tmp_path / "raw")


def test_the_packaged_pinned_table_is_the_shared_manifest(shared_manifest: list[dict[str, str]]) -> None:
    """Every file config/shared.yaml reads is pinned with the manifest's repository, commit, path and sha256."""
    from reslgan.data.dataset import read_table
    from reslgan.data.sources import pinned_table

    rows = {r["path"]: r for r in read_table(pinned_table({"files": ""}))}
    assert len(rows) == len(shared_manifest) == 944
    for m in shared_manifest:
        r = rows[m["relpath"]]
        assert (r["repo"], r["commit"], r["source_path"], r["sha256"], r["size"]) == (
            m["source_repo"], m["source_commit"], m["source_path"], m["sha256"], m["size_bytes"])
        assert (r["action"], r["style"], r["fps"]) == (m["action"], m["style"], m["fps"])
