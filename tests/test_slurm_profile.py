"""workflow/profiles/slurm and tools/slurm (make test-slurm): cheap checks that need neither SLURM nor the plugin.

`make test-slurm` runs the workflow on a real SLURM (root, apt); these tests keep its pieces honest in `make test`.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
import yaml
from conftest import workflow_copy

REPO = Path(__file__).resolve().parents[1]
PROFILE = REPO / "workflow" / "profiles" / "slurm" / "config.yaml"
TOOLS = REPO / "tools" / "slurm"
SNAKEMAKE = Path(sys.executable).with_name("snakemake")

# sbatch options snakemake-executor-plugin-slurm sets itself and refuses in slurm_extra
# (validation.get_forbidden_slurm_options of the pinned version; test_owned_options_cover_the_plugins checks it)
PLUGIN_OWNED = {
    r"--job-name[=\s]|-J\s?", r"--output[=\s]|-o\s", r"--error[=\s]|-e\s", r"--parsable", r"--export[=\s]",
    r"--comment[=\s]", r"--workdir[=\s]|-D\s", r"--account[=\s]|-A\s", r"--partition[=\s]|-p\s", r"--mem[=\s]",
    r"--mem-per-cpu[=\s]", r"--ntasks[=\s]|-n\s", r"--ntasks-per-gpu[=\s]", r"--cpus-per-task[=\s]|-c\s",
    r"--cpus-per-gpu[=\s]", r"--time[=\s]|-t\s", r"--constraint[=\s]|-C\s", r"--qos[=\s]", r"--nodes[=\s]|-N\s",
    r"--clusters[=\s]", r"--gres[=\s]", r"--gpus[=\s]",
}  # fmt: skip


def _load_checker():
    spec = importlib.util.spec_from_file_location("check_run", TOOLS / "check_run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


check_run = _load_checker()


def _profile() -> dict:
    return yaml.safe_load(PROFILE.read_text())


def _slurm_extras(profile: dict) -> list[str]:
    extras = [profile.get("default-resources", {}).get("slurm_extra")]
    extras += [res.get("slurm_extra") for res in (profile.get("set-resources") or {}).values()]
    return [str(e) for e in extras if e]


def test_profile_uses_the_executors_own_resource_mapping() -> None:
    profile = _profile()
    assert profile["executor"] == "slurm"
    defaults = profile["default-resources"]
    assert {"runtime", "mem_mb"} <= set(defaults), defaults
    # partition and account are the user's settings (documented in the profile), never a guess of ours
    assert not {"slurm_partition", "slurm_account"} & set(defaults), defaults
    assert "# slurm_partition:" in PROFILE.read_text() and "# slurm_account:" in PROFILE.read_text()
    # a job killed by the scheduler is submitted again (training resumes from its checkpoint)
    assert int(profile.get("retries", 0)) >= 1


def test_no_slurm_extra_the_plugin_owns() -> None:
    for extra in _slurm_extras(_profile()):
        owned = [p for p in PLUGIN_OWNED if re.search(p, extra)]
        assert not owned, f"slurm_extra {extra!r} sets what the plugin owns ({owned}): use resources instead"


def test_owned_options_cover_the_plugins() -> None:
    validation = pytest.importorskip("snakemake_executor_plugin_slurm.validation")
    assert set(validation.get_forbidden_slurm_options()) <= PLUGIN_OWNED


def test_slurm_extra_is_pinned_and_test_slurm_stays_out_of_make_test() -> None:
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert len(extras["slurm"]) == 1 and re.fullmatch(r"snakemake-executor-plugin-slurm==[\d.]+", extras["slurm"][0])
    makefile = (REPO / "Makefile").read_text()
    assert re.search(r"^test-slurm:", makefile, re.M)
    test_rule = re.search(r"^test:(.*)$", makefile, re.M).group(1)
    assert "slurm" not in test_rule


@pytest.mark.parametrize("script", ["test_slurm.sh", "cluster.sh"])
def test_shell_scripts_parse(script: str) -> None:
    bash = shutil.which("bash")
    if bash is None:
        pytest.skip("no bash")
    subprocess.run([bash, "-n", str(TOOLS / script)], check=True)


def test_gpu_config_key_is_the_rules_gpu_resource(tmp_path: Path) -> None:
    """The plugin turns the rules' `gpu` resource into its GPU request; `--config gpu=0` asks for none."""
    work = workflow_copy(tmp_path)
    proc = subprocess.run(
        [str(SNAKEMAKE), "-n", "results/eval", "--configfile", "config/ci.yaml", "--config", "gpu=0"],
        cwd=work, capture_output=True, text=True, timeout=120,
        env={"PATH": f"{SNAKEMAKE.parent}:/usr/bin:/bin", "HOME": str(work), "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    jobs = re.findall(r"^rule (\w+):\n(?:    .*\n)*?    resources: (.*)$", out, re.M)
    training = [res for rule, res in jobs if rule in ("pretrain_refine", "train_gan")]
    assert len(training) == 4, jobs
    assert all(re.search(r"\bgpu=0\b", res) for res in training), training
    assert not any("gpu=" in res for rule, res in jobs if rule not in ("pretrain_refine", "train_gan")), jobs


DRY_RUN = """Building DAG of jobs...
Job stats:
job                count
---------------  -------
pretrain_refine        1
train_gan              2
total                  3

Reasons:
"""


def test_checker_job_stats() -> None:
    assert check_run.job_stats(DRY_RUN) == {"pretrain_refine": 1, "train_gan": 2}
    with pytest.raises(SystemExit):
        check_run.job_stats(DRY_RUN.replace("total                  3", "total                  4"))


def _metrics(path: Path, traj: float, ms: float) -> Path:
    table = pa.table({"method": ["reslgan", "identity"], "style": ["tired", "tired"], "clip": ["a", "a"],
                      "traj_err_m": [traj, float("nan")], "ms": [ms, 1.0], "fps": [1000 / ms, 1.0]})  # fmt: skip
    pq.write_table(table, path)
    return path


def test_checker_metrics_ignore_only_timing(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    a = _metrics(tmp_path / "a.parquet", 0.5, 3.0)
    same_but_slower = _metrics(tmp_path / "b.parquet", 0.5, 30.0)
    other = _metrics(tmp_path / "c.parquet", 0.5000001, 3.0)
    check_run.cmd_metrics(type("A", (), {"a": a, "b": same_but_slower})())
    assert "2 rows x 4 columns equal" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        check_run.cmd_metrics(type("A", (), {"a": a, "b": other})())


def test_checker_weights_bit_identical(tmp_path: Path) -> None:
    state = {"generator": {"w": torch.arange(6.0).reshape(2, 3)}, "meta": {"step": 3}}
    torch.save(state, tmp_path / "a.pt")
    torch.save(state, tmp_path / "b.pt")
    state["generator"]["w"] = state["generator"]["w"] + 1e-7
    torch.save(state, tmp_path / "c.pt")
    check_run.cmd_weights(type("A", (), {"a": tmp_path / "a.pt", "b": tmp_path / "b.pt"})())
    with pytest.raises(SystemExit):
        check_run.cmd_weights(type("A", (), {"a": tmp_path / "a.pt", "b": tmp_path / "c.pt"})())
    # the npz model files: every numeric array compared, the JSON record skipped
    import numpy as np

    for name, w in (("a", 0.0), ("b", 0.0), ("c", 1e-7)):
        np.savez(tmp_path / f"{name}.npz", meta=np.array('{"k": 1}'), **{"generator/w": np.arange(6.0) + w})
    check_run.cmd_weights(type("A", (), {"a": tmp_path / "a.npz", "b": tmp_path / "b.npz"})())
    with pytest.raises(SystemExit):
        check_run.cmd_weights(type("A", (), {"a": tmp_path / "a.npz", "b": tmp_path / "c.npz"})())


def test_checker_finds_processes_of_the_runs_jobs(tmp_path: Path) -> None:
    """`leftovers`: a process whose environment names one of the run's SLURM jobs is found, others are not."""
    for pid, env in (("101", b"PATH=/bin\0SLURM_JOB_ID=11\0"), ("102", b"SLURM_JOB_ID=7\0"), ("103", b"HOME=/\0")):
        (tmp_path / pid).mkdir()
        (tmp_path / pid / "environ").write_bytes(env)
        (tmp_path / pid / "cmdline").write_bytes(b"python\0-m\0snakemake\0")
    (tmp_path / "104").mkdir()  # unreadable (gone meanwhile): skipped
    (tmp_path / "self").mkdir()
    assert check_run.job_processes({"11", "12"}, tmp_path) == [(101, "11", "python -m snakemake")]
    assert check_run.job_processes({"12"}, tmp_path) == []
