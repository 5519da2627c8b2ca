"""The Snakemake workflow itself, run in a subprocess on a copy of the workflow files."""

from __future__ import annotations

import csv
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import REPO, workflow_copy

from reslgan.data.shards import load_index

SNAKEMAKE = Path(sys.executable).with_name("snakemake")

pytestmark = pytest.mark.slow


def _snakemake(work: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    env_path = f"{SNAKEMAKE.parent}:{Path('/usr/bin')}:{Path('/bin')}"
    proc = subprocess.run(
        [str(SNAKEMAKE), "-j2", *args], cwd=work, capture_output=True, text=True, timeout=timeout,
        env={"PATH": env_path, "HOME": str(work), "PYTHONHASHSEED": "0", "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    if proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}")
    return proc


def _planned(proc: subprocess.CompletedProcess) -> dict[str, int]:
    """The jobs a dry run plans, from its job-stats table (rule -> count)."""
    jobs = {rule: int(n) for rule, n in re.findall(r"^(\w+)\s+(\d+)$", proc.stdout + proc.stderr, re.M)}
    jobs.pop("total", None)
    return jobs


@pytest.mark.parametrize("overlay", [None, "config/ci.yaml", "config/shared.yaml"])
def test_lint_finds_only_the_justified_conda_note(tmp_path: Path, overlay: str | None) -> None:
    """README 'Linting' explains the one finding left: rules name no conda env (the venv is the env)."""
    work = workflow_copy(tmp_path)
    args = [str(SNAKEMAKE), "--lint"] + (["--configfile", overlay] if overlay else [])
    proc = subprocess.run(args, cwd=work, capture_output=True, text=True, timeout=120,
                          env={"PATH": f"{SNAKEMAKE.parent}:/usr/bin:/bin", "HOME": str(work),
                               "PYTHONPATH": str(REPO)})  # fmt: skip
    findings = [line.strip() for line in (proc.stdout + proc.stderr).splitlines() if line.strip().startswith("* ")]
    assert findings, "expected the documented conda finding"
    assert set(findings) == {"* Specify a conda environment or container for each rule.:"}, findings


def test_ci_config_until_shards(tmp_path: Path) -> None:
    work = workflow_copy(tmp_path)
    _snakemake(work, "--configfile", "config/ci.yaml", "--until", "shards")
    index = load_index(work / "data" / "shards" / "index.parquet")
    assert set(index["style"]) == {"neutral", "tired", "zombie"}
    assert set(index["split"]) == {"train", "val", "test"}
    assert (work / "data" / "shards" / "stats.npz").is_file()
    assert (work / "data" / "rejects.tsv").is_file()
    # nothing to do on a rerun
    proc = _snakemake(work, "-n", "--configfile", "config/ci.yaml", "--until", "shards")
    assert re.search(r"^total\s+0$", proc.stdout + proc.stderr, re.M), proc.stdout + proc.stderr


def test_an_edit_reruns_only_the_rules_that_use_its_section(tmp_path: Path) -> None:
    """A gan key (typed from --config strings) plans the GAN only, a refine key the refine net and the GAN again, a
    judges key the judges and the GAN they choose the snapshot of."""
    work = workflow_copy(tmp_path)
    _snakemake(work, "--configfile", "config/ci.yaml", "--until", "pretrain_refine", "judges")
    refine = torch.load(work / "results" / "models" / "refine.pt", weights_only=True)
    assert set(refine["meta"]["config"]) == {"fps", "refine"}  # its identity and metadata hold no gan keys
    target = ["results/models/gan_full.npz", "-n", "--configfile", "config/ci.yaml"]
    assert _planned(_snakemake(work, *target)) == {"train_gan": 1}
    for gan_edit in ("train={gan: {epochs: 3, lr_g: 5.0e-4}}", "train={generator: {hidden: 8}, inference: {}}",
                     "evaluate={gram_iterations: 3}"):  # fmt: skip
        assert _planned(_snakemake(work, *target, "--config", gan_edit)) == {"train_gan": 1}, gan_edit
    assert _planned(_snakemake(work, *target, "--config", "train={refine: {epochs: 3}}")) == {
        "pretrain_refine": 1, "train_gan": 1}  # fmt: skip
    assert _planned(_snakemake(work, *target, "--config", "evaluate={classifier_epochs: 2}")) == {
        "judges": 1, "train_gan": 1}  # fmt: skip
    with pytest.raises(AssertionError, match=r"train\.gan\.epochs: 'three' is not of type"):
        _snakemake(work, *target, "--config", "train={gan: {epochs: three}}")


def test_bad_file_is_rejected_or_stops_the_run(tmp_path: Path) -> None:
    work = workflow_copy(tmp_path)
    folder = work / "mine"
    folder.mkdir()
    _snakemake(work, "--configfile", "config/ci.yaml", "--until", "synthesize")
    good = sorted((work / "data" / "raw" / "synthetic").glob("*.bvh"))
    for path in good:
        shutil.copy(path, folder / path.name)
    (folder / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n")
    with open(folder / "labels.tsv", "w") as fh:
        fh.write("path\taction\tstyle\tsubject\n")
        for path in good:
            style = path.stem.split("_")[0]
            fh.write(f"{path.name}\twalk\t{style}\ts\n")
        fh.write("broken.bvh\twalk\tneutral\ts\n")
    overlay = work / "mine.yaml"
    overlay.write_text(f"source: bvh_dir\ndata_dir: data/mine\nbvh_dir:\n  labels: {folder / 'labels.tsv'}\n")
    _snakemake(work, "--configfile", "config/ci.yaml", str(overlay), "--until", "shards")
    with open(work / "data" / "mine" / "rejects.tsv") as fh:
        rejects = list(csv.DictReader(fh, delimiter="\t"))
    bad = [r for r in rejects if r["file"].endswith("broken.bvh")]
    assert len(bad) == 1 and bad[0]["stage"] == "parse" and "broken.bvh:4:" in bad[0]["reason"]

    overlay.write_text(overlay.read_text().replace("data/mine", "data/mine_fail") + "on_bad_input: fail\n")
    with pytest.raises(AssertionError, match=r"broken\.bvh:4"):
        _snakemake(work, "--configfile", "config/ci.yaml", str(overlay), "--until", "shards")
    clips = work / "data" / "mine_fail" / "clips"
    assert len(list(clips.glob("batch_*.h5"))) < 2  # the batch with the bad file wrote nothing
    assert not list(clips.glob(".*tmp*"))  # and left no temporary file
    assert not (work / "data" / "mine_fail" / "shards").exists()


def test_shared_config_until_shards(tmp_path: Path, shared_mocap: Path) -> None:
    work = workflow_copy(tmp_path)
    overlay = work / "where.yaml"
    overlay.write_text(f"bvh_dir:\n  root: {shared_mocap}\n  labels: {shared_mocap / 'MANIFEST.tsv'}\n")
    _snakemake(work, "--configfile", "config/shared.yaml", str(overlay), "--until", "shards")
    index = load_index(work / "data" / "shared" / "shards" / "index.parquet")
    assert len(set(index["clip"])) > 800
    assert {"neutral", "tired", "old"} <= set(index["style"])
    with open(work / "data" / "shared" / "rejects.tsv") as fh:
        stages = {r["stage"] for r in csv.DictReader(fh, delimiter="\t")}
    assert stages <= {"select", "shards"}  # every real file parses and retargets


def test_ci_target_results_eval_end_to_end(tmp_path: Path) -> None:
    """The CI target from a clean folder: every stage runs and results/eval holds every promised file."""
    import pyarrow.parquet as pq

    work = workflow_copy(tmp_path)
    _snakemake(work, "results/eval", "--configfile", "config/ci.yaml", timeout=1500)
    models = work / "results" / "models"
    for name in ("refine", "gan_full", "gan_no_recon", "gan_with_refine"):
        path = models / (f"{name}.pt" if name == "refine" else f"{name}.npz")
        assert path.is_file() and (models / f"{name}.log.csv").is_file()
        assert (models / f"{name}_curve.png").stat().st_size > 1000
        if name == "refine":
            assert isinstance(torch.load(path, weights_only=True), dict)  # plain tensors and data only
        else:
            with np.load(path, allow_pickle=False) as z:  # plain arrays only, no pickle
                assert "meta" in z.files
    ev = work / "results" / "eval"
    for name in ("metrics.parquet", "summary.md", "summary.csv", "report.html"):
        assert (ev / name).stat().st_size > 100, name
    methods = set(pq.read_table(ev / "metrics.parquet").column("method").to_pylist())
    assert {"reslgan", "no_recon", "with_refine", "identity", "gram"} <= methods
    figures = {p.name for p in (ev / "figures").glob("*.png")}
    assert {"fig7_ablation.png", "metrics_by_method.png", "training_curves.png"} <= figures
    assert any(n.startswith("fig5_time_") for n in figures) and any(n.startswith("fig6_spectrum_") for n in figures)
    assert list((ev / "samples").rglob("*.bvh")) and list((ev / "samples").rglob("*.gif"))

    # Snakemake's own report picks up the evaluation figures and report.html
    _snakemake(work, "--report", "sm_report.html", "--configfile", "config/ci.yaml")
    assert (work / "sm_report.html").stat().st_size > 100_000

    # -R train_gan reruns the GANs and what depends on them, nothing upstream
    proc = _snakemake(work, "results/eval", "-n", "--configfile", "config/ci.yaml", "-R", "train_gan")
    assert _planned(proc) == {"train_gan": 3, "evaluate": 1}

    # A library of clips stylised by the workflow: every input into every style, a bad file reported and skipped
    library = work / "library"
    library.mkdir()
    raw = sorted((work / "data" / "raw" / "synthetic").glob("neutral_*.bvh"))[:2]
    for path in raw:
        shutil.copy(path, library / path.name)
    (library / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n")
    overlay = work / "library.yaml"
    overlay.write_text(f"stylize:\n  inputs: [{library}]\n")
    _snakemake(work, "results/stylized", "--configfile", "config/ci.yaml", str(overlay))
    out = work / "results" / "stylized"
    written = sorted(str(p.relative_to(out)) for p in out.rglob("*.bvh"))
    assert written == sorted(f"{s}/{p.name}" for s in ("tired", "zombie") for p in raw), written
    with open(out / "rejects.tsv") as fh:
        rejects = list(csv.DictReader(fh, delimiter="\t"))
    assert [r["file"] for r in rejects] == [str(library / "broken.bvh")] and rejects[0]["stage"] == "stylize"
    with open(out / "index.tsv") as fh:
        assert len(list(csv.DictReader(fh, delimiter="\t"))) == 4


def test_headline_over_training_seeds(tmp_path: Path) -> None:
    """results/seeds/summary.md: the same data split, one model set and evaluation per training seed."""
    work = workflow_copy(tmp_path)
    overlay = work / "seeds.yaml"
    overlay.write_text("seeds: [0, 1]\nvariants: [full]\nevaluate:\n  methods: [reslgan, identity]\n")
    proc = _snakemake(work, "results/seeds/summary.md", "--configfile", "config/ci.yaml", str(overlay), timeout=1500)
    jobs = dict(re.findall(r"^(\w+)\s+(\d+)$", proc.stdout + proc.stderr, re.M))
    assert jobs["pretrain_refine_seed"] == "2" and jobs["train_gan_seed"] == "2" and jobs["evaluate_seed"] == "2"
    assert jobs["judges"] == "1"  # one set of judges grades every seed
    for seed in (0, 1):
        notes = (work / "results" / "seeds" / str(seed) / "eval" / "summary.md").read_text()
        assert "judges loaded from results/judges (seeds [0, 1, 2])" in notes
    from reslgan.inference.model_file import load_model_file

    a = load_model_file(work / "results" / "seeds" / "0" / "models" / "gan_full.npz")
    b = load_model_file(work / "results" / "seeds" / "1" / "models" / "gan_full.npz")
    assert a[0].extra["seed"] == 0 and b[0].extra["seed"] == 1
    assert any(not np.array_equal(a[1][k], b[1][k]) for k in a[1])  # other weights
    summary = (work / "results" / "seeds" / "summary.md").read_text()
    assert "Headline over training seeds 0, 1" in summary and "±" in summary
    with open(work / "results" / "seeds" / "headline_seeds.csv") as fh:
        rows = list(csv.DictReader(fh))
    identity = [r for r in rows if r["method"] == "identity" and r["group"] == "all"][0]
    # the same inputs for every seed: identity's content error is 0 in each, so its interval is 0 too
    assert float(identity["traj_end_err_m"]) < 1e-6 and float(identity["traj_end_err_m_ci95"]) < 1e-6
    assert int(identity["seeds"]) == 2


def test_cmu_source_from_a_local_mirror(tmp_path: Path, shared_mocap: Path) -> None:
    """The CMU source kind (config/cmu.yaml), with a local mirror folder standing in for the public one."""
    work = workflow_copy(tmp_path)
    overlay = work / "mirror.yaml"
    overlay.write_text(
        f"download:\n  source: {shared_mocap / 'cmu' / 'mb2010'}\n  trials:\n"
        "    - {trial: '12_01', action: walk, style: neutral}\n    - {trial: '13_29', action: other, style: neutral}\n"
    )
    _snakemake(work, "--until", "prepare", "--configfile", "config/cmu.yaml", str(overlay))
    with open(work / "data" / "cmu" / "catalog.tsv") as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    assert [(r["clip"], r["fps"]) for r in rows] == [("cmu__12_01", "120"), ("cmu__13_29", "120")]
    lock = (work / "data" / "cmu" / "raw" / "cmu" / "download.lock").read_text()
    assert "14b0b93891225d3589c6e495a901d388952ab078776adff6c5d10b09c7416d88" in lock  # 12_01's sha256


def test_offline_download_is_one_clear_error(tmp_path: Path) -> None:
    work = workflow_copy(tmp_path)
    overlay = work / "offline.yaml"
    overlay.write_text("download:\n  source: 'http://127.0.0.1:9/{trial}.bvh'\n  retries: 0\n  timeout_s: 2\n")
    with pytest.raises(AssertionError) as failed:
        _snakemake(work, "--until", "download", "--configfile", "config/cmu.yaml", str(overlay))
    errors = [line for line in str(failed.value).splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "download.source" in errors[0]
    assert not (work / "data" / "cmu" / "catalog.tsv").exists()


def test_fewshot_target(tmp_path: Path) -> None:
    """results/fewshot/summary.md: a style left out of R and G, added back from 1 and 2 clips, evaluated beside the
    model trained with it; the left-out model never saw the style, the added ones list it."""
    from reslgan.inference.model_file import load_model_file

    work = workflow_copy(tmp_path)
    overlay = work / "fewshot.yaml"
    overlay.write_text("variants: [full]\nfewshot: {styles: [zombie], clips: [1, 2], steps: 4, draws: 2}\n")
    proc = _snakemake(work, "results/fewshot/summary.md", "--configfile", "config/ci.yaml", str(overlay),
                      timeout=1500)  # fmt: skip
    jobs = _planned(proc)
    assert jobs["pretrain_refine_fewshot"] == 1 and jobs["train_gan_fewshot"] == 1 and jobs["add_style_fewshot"] == 2
    assert jobs["add_style_fewshot_draw"] == 2  # the second draw of 1 and of 2 clips
    models = work / "results" / "fewshot" / "zombie" / "models"
    left_out = load_model_file(models / "gan_full.npz")[0]
    assert left_out.styles == ["tired"] and left_out.extra["excluded_styles"] == ["zombie"]
    added = load_model_file(models / "added_2.npz")[0]
    assert added.styles == ["tired", "zombie"] and len(added.extra["added_styles"]["zombie"]["clips"]) == 2
    with open(work / "results" / "fewshot" / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    methods = {r["method"] for r in rows if r["group"] == "all"}
    assert {"reslgan", "added_1", "added_2", "added_1_d1", "added_2_d1", "added_2_mean", "identity",
            "offset"} <= methods
    assert all(r["style"] == "zombie" for r in rows)
    by_method = {r["method"]: r for r in rows if r["group"] == "all"}
    assert float(by_method["added_2_mean"]["SRA"]) == pytest.approx(
        (float(by_method["added_2"]["SRA"]) + float(by_method["added_2_d1"]["SRA"])) / 2)  # fmt: skip
    draw0, draw1 = (load_model_file(models / f"{m}.npz")[0].extra["added_styles"]["zombie"]
                    for m in ("added_2", "added_2_d1"))  # fmt: skip
    assert draw1["seed"] == draw0["seed"] + 1  # the second draw: another clip order and add-style seed
    assert all(float(r["add_style_cpu_s"]) > 0 for r in rows if r["method"].startswith("added_"))
    assert "# Few-shot styles" in (work / "results" / "fewshot" / "summary.md").read_text()

    # the added model file is an ordinary one: the workflow's batch stylization takes it, in the new style
    library = work / "library"
    library.mkdir()
    source = sorted((work / "data" / "raw" / "synthetic").glob("neutral_*.bvh"))[0]
    shutil.copy(source, library / source.name)
    overlay.write_text(f"stylize: {{inputs: [{library}], styles: [zombie], model: {models / 'added_2.npz'}}}\n")
    _snakemake(work, "results/stylized", "--configfile", "config/ci.yaml", str(overlay))
    assert (work / "results" / "stylized" / "zombie" / source.name).is_file()


@pytest.mark.shared
def test_public_source_from_a_loopback_mirror_builds_the_shared_shards(tmp_path: Path, shared_mocap: Path) -> None:
    """The default config (config.yaml, source: public) fetches every pinned file from a mirror in the public
    layout (<owner>/<repo>/<commit>/<path>, here a server on 127.0.0.1), each matching its sha256, and builds the
    same shards as config/shared.yaml reading ../shared/mocap: the same clips, styles, actions and splits, the same
    windows."""
    import functools
    import threading
    from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

    from reslgan.data.dataset import read_table
    from reslgan.data.shards import load_windows
    from reslgan.data.sources import pinned_table

    www = tmp_path / "www"
    for row in read_table(pinned_table({})):
        link = www / row["repo"] / row["commit"] / row["source_path"]
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(shared_mocap / row["path"])

    class Quiet(SimpleHTTPRequestHandler):
        def log_message(self, format: str, *args: object) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(www)))
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    work = workflow_copy(tmp_path)
    try:
        _snakemake(work, "--until", "shards", "--config",
                   f"download={{github_raw: 'http://127.0.0.1:{server.server_address[1]}'}}")  # fmt: skip
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)
    _snakemake(work, "--until", "shards", "--configfile", "config/shared.yaml", "--config",
               f"bvh_dir={{root: '{shared_mocap}', labels: '{shared_mocap / 'MANIFEST.tsv'}'}}")  # fmt: skip
    import hashlib

    import yaml

    styles = yaml.safe_load((work / "config.yaml").read_text())["styles"]
    pinned = {r["path"]: r["sha256"] for r in read_table(pinned_table({})) if r["style"] in styles}
    raw = work / "data" / "raw" / "public"
    fetched = {str(p.relative_to(raw)): hashlib.sha256(p.read_bytes()).hexdigest() for p in raw.rglob("*.bvh")}
    assert fetched == pinned and len(fetched) == 863  # the configured styles' files only, each as pinned
    public = work / "data" / "shards" / "index.parquet"
    shared = work / "data" / "shared" / "shards" / "index.parquet"
    a, b = load_index(public), load_index(shared)
    keys = ("clip", "style", "action", "subject", "family", "start", "split")
    assert [tuple(map(str, r)) for r in zip(*(a[k] for k in keys), strict=True)] == [
        tuple(map(str, r)) for r in zip(*(b[k] for k in keys), strict=True)]
    wa, _ = load_windows(public)
    wb, _ = load_windows(shared)
    np.testing.assert_array_equal(wa, wb)
