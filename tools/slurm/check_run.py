"""Checks of `make test-slurm` (tools/slurm/test_slurm.sh): did every job go through sbatch, are the results equal.

    check_run.py jobs --dry-run DRY.log --log RUN.log [--killed RULE]   every Snakemake job = a SLURM job
    check_run.py metrics A.parquet B.parquet                            equal, timing columns aside
    check_run.py weights A.pt|A.npz B.pt|B.npz                          every tensor equal (weights_only / npz load)
    check_run.py resume --log RUN.log --rule train_gan --max-steps N    the killed job's rerun resumed
    check_run.py leftovers --log RUN.log [--log ...] [--wait S]         no process of those SLURM jobs is left here

Each prints what it compared and exits 1 (with the reason) when a check fails.
"""

from __future__ import annotations

import argparse
import math
import re
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

TIMING_COLUMNS = ("ms", "fps")  # wall-clock cost per clip: differs between any two runs
SUBMITTED = re.compile(r"Job (\d+) has been submitted with SLURM jobid (\d+) \(log: (.+?)\)\.?$")
FINISHED = re.compile(r"Finished jobid: (\d+) \(Rule: (\w+)\)")
RUN_ID = re.compile(r"SLURM run ID: (\S+)")


def fail(message: str) -> None:
    print(f"FAIL: {message}", file=sys.stderr)
    raise SystemExit(1)


def job_stats(text: str) -> Counter:
    """The first "Job stats:" table of a Snakemake log (rule -> count)."""
    lines = text.splitlines()
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "Job stats:")
    except StopIteration:
        fail("no 'Job stats:' table in the dry-run log")
    counts: Counter = Counter()
    for line in lines[start + 3:]:
        parts = line.split()
        if len(parts) != 2 or not parts[1].isdigit():
            break
        if parts[0] == "total":
            if sum(counts.values()) != int(parts[1]):
                fail(f"job stats do not add up: {dict(counts)} vs total {parts[1]}")
            return counts
        counts[parts[0]] = int(parts[1])
    fail("no 'total' row in the dry-run job stats")
    raise AssertionError


def scontrol(job_id: str) -> dict[str, str] | None:
    """`scontrol show job ID` as a dict, or None when the controller no longer knows the job."""
    res = subprocess.run(["scontrol", "-o", "show", "job", job_id], capture_output=True, text=True, timeout=30)
    if res.returncode != 0 or not res.stdout.strip():
        return None
    fields = {}
    for token in res.stdout.split():
        key, sep, value = token.partition("=")
        if sep and key not in fields:
            fields[key] = value
    return fields


def cmd_jobs(args: argparse.Namespace) -> None:
    expected = job_stats(Path(args.dry_run).read_text())
    text = Path(args.log).read_text()
    run_ids = set(RUN_ID.findall(text))
    if len(run_ids) != 1:
        fail(f"{args.log}: expected one 'SLURM run ID' line, found {sorted(run_ids)}")
    run_id = run_ids.pop()
    submissions: dict[str, list[tuple[str, Path]]] = {}
    for line in text.splitlines():
        m = SUBMITTED.search(line)
        if m:
            submissions.setdefault(m.group(1), []).append((m.group(2), Path(m.group(3))))
    finished = dict(FINISHED.findall(text))  # snakemake job id -> rule
    ran = Counter(finished.values())
    if ran != expected:
        fail(f"jobs finished per rule {dict(ran)} != the dry run's {dict(expected)}")
    missing = sorted(j for j in finished if j not in submissions)
    if missing:
        fail(f"Snakemake jobs {missing} finished without an sbatch submission")
    killed_rule = args.killed
    n_cancelled = 0
    rows = []
    for job, rule in sorted(finished.items(), key=lambda kv: int(kv[0])):
        attempts = submissions[job]
        for k, (slurm_id, log) in enumerate(attempts):
            last = k == len(attempts) - 1
            if not log.is_file():
                fail(f"job {job} ({rule}): no SLURM log {log} (sbatch output of SLURM job {slurm_id})")
            if not re.search(rf"^(local)?rule {rule}:$", log.read_text(errors="replace"), re.M):
                fail(f"{log}: the SLURM job's output does not show rule {rule} running inside it")
            info = scontrol(slurm_id)
            state = info["JobState"] if info else "(purged by slurmctld: MinJobAge)"
            if info:
                if info.get("JobName") != run_id:
                    fail(f"SLURM job {slurm_id}: JobName {info.get('JobName')!r} is not this run's {run_id}")
                if not info.get("Comment", "").startswith(f"rule_{rule}"):
                    fail(f"SLURM job {slurm_id}: comment {info.get('Comment')!r} is not rule {rule}")
                want = "COMPLETED" if last else ("CANCELLED", "FAILED")
                if (last and state != want) or (not last and state not in want):
                    fail(f"job {job} ({rule}) attempt {k + 1}: SLURM job {slurm_id} is {state}, expected {want}")
            if not last:
                n_cancelled += state == "CANCELLED"
            rows.append(f"  snakemake job {job:>3} {rule:<16} attempt {k + 1}: SLURM job {slurm_id:>5} {state}")
    print("\n".join(rows))
    n_slurm = sum(len(v) for v in submissions.values())
    extra = {j: v for j, v in submissions.items() if j not in finished}
    if extra:
        fail(f"SLURM submissions for jobs that never finished: {extra}")
    retried = {j: finished[j] for j, v in submissions.items() if len(v) > 1}
    if killed_rule:
        if not retried or set(retried.values()) != {killed_rule} or n_cancelled != len(retried):
            fail(f"expected exactly the killed {killed_rule} job to be cancelled once and resubmitted; "
                 f"resubmitted: {retried}, cancelled attempts: {n_cancelled}")
    elif retried:
        fail(f"jobs were resubmitted though none was killed: {retried}")
    print(f"OK: {sum(expected.values())} Snakemake jobs ({dict(expected)}), {n_slurm} sbatch submissions "
          f"(SLURM run {run_id}), every job ran through SLURM" + (f", {len(retried)} resubmitted after scancel"
                                                                  if retried else ""))


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def cmd_metrics(args: argparse.Namespace) -> None:
    import pyarrow.parquet as pq

    tables = [pq.read_table(p) for p in (args.a, args.b)]
    if tables[0].schema != tables[1].schema:
        fail(f"schemas differ:\n{tables[0].schema}\n---\n{tables[1].schema}")
    cols = [c for c in tables[0].column_names if c not in TIMING_COLUMNS]
    key = [c for c in ("method", "style", "clip") if c in cols]
    rows = []
    for t in tables:
        data = t.select(cols).to_pylist()
        rows.append(sorted(data, key=lambda r: tuple(str(r[k]) for k in key)))
    if len(rows[0]) != len(rows[1]):
        fail(f"{len(rows[0])} rows vs {len(rows[1])}")
    diffs = []
    for ra, rb in zip(*rows, strict=True):
        for c in cols:
            if not _same(ra[c], rb[c]):
                diffs.append(f"  {tuple(ra[k] for k in key)} {c}: {ra[c]!r} vs {rb[c]!r}")
    if diffs:
        fail(f"{len(diffs)} values differ:\n" + "\n".join(diffs[:20]))
    print(f"OK: {args.a} == {args.b}: {len(rows[0])} rows x {len(cols)} columns equal "
          f"(timing columns {', '.join(c for c in TIMING_COLUMNS if c in tables[0].column_names)} aside)")


def _tensors(obj: object, prefix: str = ""):
    import torch

    if isinstance(obj, torch.Tensor):
        yield prefix, obj
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _tensors(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            yield from _tensors(v, f"{prefix}[{i}]")


def _load_arrays(path: str | Path) -> dict:
    """Every tensor of a torch file (weights_only load), or every array of a pickle-free ``.npz`` model file."""
    import numpy as np
    import torch

    if str(path).endswith(".npz"):
        with np.load(path, allow_pickle=False) as arrays:
            return {k: torch.from_numpy(np.array(arrays[k])) for k in arrays.files if arrays[k].dtype.kind in "fiub"}
    return dict(_tensors(torch.load(path, map_location="cpu", weights_only=True)))


def cmd_weights(args: argparse.Namespace) -> None:
    import torch

    loaded = [_load_arrays(p) for p in (args.a, args.b)]
    if loaded[0].keys() != loaded[1].keys():
        fail(f"different tensors: {sorted(loaded[0].keys() ^ loaded[1].keys())[:10]}")
    if not loaded[0]:
        fail(f"{args.a}: no tensors")
    bad = [k for k in loaded[0] if not torch.equal(loaded[0][k], loaded[1][k])]
    if bad:
        worst = max((loaded[0][k].double() - loaded[1][k].double()).abs().max().item() for k in bad
                    if loaded[0][k].shape == loaded[1][k].shape and loaded[0][k].is_floating_point())
        fail(f"{len(bad)} of {len(loaded[0])} tensors differ (e.g. {bad[:5]}; max |diff| {worst:.3g})")
    n = sum(t.numel() for t in loaded[0].values())
    print(f"OK: {args.a} == {args.b}: {len(loaded[0])} tensors, {n} values, bit-identical")


def cmd_resume(args: argparse.Namespace) -> None:
    text = Path(args.log).read_text()
    attempts: dict[str, list[tuple[str, Path]]] = {}
    for line in text.splitlines():
        m = SUBMITTED.search(line)
        if m and f"/rule_{args.rule}/" in m.group(3):
            attempts.setdefault(m.group(1), []).append((m.group(2), Path(m.group(3))))
    retried = [v for v in attempts.values() if len(v) == 2]
    if len(retried) != 1:
        fail(f"expected one {args.rule} job submitted twice, got {attempts}")
    (first, _), (second, second_log) = retried[0]
    info = scontrol(first)
    if info and info["JobState"] != "CANCELLED":
        fail(f"SLURM job {first} (the killed one) is {info['JobState']}, not CANCELLED")
    found = re.findall(r"resuming at step (\d+)", second_log.read_text())
    if not found:
        fail(f"{second_log}: the rerun did not resume from a checkpoint ('resuming at step N' missing)")
    step = int(found[-1])
    if not 0 < step < args.max_steps:
        fail(f"resumed at step {step}: not inside (0, {args.max_steps})")
    print(f"OK: {args.rule} SLURM job {first} cancelled ({info['JobState'] if info else 'purged'}), "
          f"resubmitted as {second}, which resumed at step {step} of {args.max_steps}")


def job_processes(job_ids: set[str], proc: Path = Path("/proc")) -> list[tuple[int, str, str]]:
    """(pid, SLURM job id, command line) of every process on this host whose environment has one of ``job_ids``."""
    found = []
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            env = (entry / "environ").read_bytes().split(b"\0")
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:  # gone meanwhile, a kernel thread, or not ours to read
            continue
        job = next((v[len(b"SLURM_JOB_ID="):].decode() for v in env if v.startswith(b"SLURM_JOB_ID=")), None)
        if job in job_ids:
            found.append((int(entry.name), job, cmdline))
    return sorted(found)


def cmd_leftovers(args: argparse.Namespace) -> None:
    """A finished or cancelled job leaves no process behind (e.g. one reparented to init that SLURM lost track of)."""
    job_ids = {m.group(2) for log in args.log for line in Path(log).read_text().splitlines()
               if (m := SUBMITTED.search(line))}  # fmt: skip
    if not job_ids:
        fail(f"no SLURM submissions in {args.log}")
    deadline = time.monotonic() + args.wait  # a cancelled job's processes get SIGKILL only after KillWait
    while (left := job_processes(job_ids)) and time.monotonic() < deadline:
        time.sleep(1)
    if left:
        fail(f"{len(left)} processes of this run's SLURM jobs are still alive {args.wait:g} s after the run:\n"
             + "\n".join(f"  pid {pid} (SLURM job {job}): {cmd[:200]}" for pid, job, cmd in left))
    print(f"OK: no process of this run's {len(job_ids)} SLURM jobs is left on this host")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("jobs")
    p.add_argument("--dry-run", required=True)
    p.add_argument("--log", required=True)
    p.add_argument("--killed", default=None, help="rule whose job was scancelled once")
    for name in ("metrics", "weights"):
        p = sub.add_parser(name)
        p.add_argument("a")
        p.add_argument("b")
    p = sub.add_parser("resume")
    p.add_argument("--log", required=True)
    p.add_argument("--rule", required=True)
    p.add_argument("--max-steps", type=int, required=True)
    p = sub.add_parser("leftovers")
    p.add_argument("--log", required=True, action="append", help="a Snakemake log of the run (repeatable)")
    p.add_argument("--wait", type=float, default=60.0, help="seconds to wait for processes to go (default 60)")
    args = parser.parse_args()
    {"jobs": cmd_jobs, "metrics": cmd_metrics, "weights": cmd_weights, "resume": cmd_resume,
     "leftovers": cmd_leftovers}[args.cmd](args)


if __name__ == "__main__":
    main()
