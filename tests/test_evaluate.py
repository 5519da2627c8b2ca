"""Classifiers on separable windows, and the evaluation stage end to end on tiny synthetic data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from reslgan.evaluate.classifiers import MotionClassifier, load_classifier, save_classifier, train_classifier
from reslgan.evaluate.report import EvaluationSummary, format_value, markdown_table, render_report

FPS = 30.0


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """One intra-op thread: tiny models gain nothing from two, and lose a lot on a busy 2-core machine."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def separable_windows(n: int, w: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Noise windows whose class is the frequency (1, 2 or 3.5 Hz) of a random-phase sine on three channels."""
    labels = np.array(["slow", "mid", "fast"] * (n // 3))
    freq = {"slow": 1.0, "mid": 2.0, "fast": 3.5}
    t = np.arange(w) / FPS
    x = rng.normal(0, 0.3, (len(labels), w, 66)).astype(np.float32)
    for i, label in enumerate(labels):
        x[i, :, 45:48] += 0.5 * np.sin(2 * np.pi * freq[label] * t + rng.uniform(0, 2 * np.pi))[:, None]
    return x, labels


def test_classifier_learns_separable_windows_and_round_trips(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    x, y = separable_windows(300, 60, rng)
    xt, yt = separable_windows(90, 60, rng)
    flat = x.reshape(-1, 66)
    clf = train_classifier(x, y, flat.mean(0), flat.std(0), label="style", epochs=5, steps_per_epoch=20, seed=1)
    acc = clf.accuracy(xt, yt)
    assert acc["accuracy"] >= 0.95 and acc["n"] == 90
    assert set(acc["per_class"]) == {"slow", "mid", "fast"} and all(v["n"] == 30 for v in acc["per_class"].values())
    # Whole clips of another length are classified through the same windows.
    long_clip = np.concatenate([xt[0], xt[3], xt[6]])  # three "slow" windows back to back (yt[0::3] == "slow")
    assert clf.predict_clip(long_clip)[0] == yt[0]
    assert clf.embed(xt[:5]).shape == (5, 128)

    path = tmp_path / "clf.pt"
    save_classifier(clf, path)
    blob = torch.load(path, weights_only=True)
    assert set(blob) == {"state_dict", "meta"} and blob["meta"]["classes"] == ["fast", "mid", "slow"]
    again = load_classifier(path)
    np.testing.assert_array_equal(again.logits(xt), clf.logits(xt))
    assert again.label == "style" and again.window == 60


def test_classifier_training_is_deterministic() -> None:
    rng = np.random.default_rng(2)
    x, y = separable_windows(60, 32, rng)
    flat = x.reshape(-1, 66)
    a = train_classifier(x, y, flat.mean(0), flat.std(0), epochs=2, steps_per_epoch=5, seed=4)
    b = train_classifier(x, y, flat.mean(0), flat.std(0), epochs=2, steps_per_epoch=5, seed=4)
    for key, value in a.model.state_dict().items():
        assert torch.equal(value, b.model.state_dict()[key]), key


def test_ensemble_is_the_mean_of_its_members() -> None:
    """One member judges exactly as that classifier; two judge by their mean probabilities; unlike members fail."""
    from reslgan.evaluate.classifiers import Ensemble

    rng = np.random.default_rng(3)
    x, y = separable_windows(90, 32, rng)
    flat = x.reshape(-1, 66)
    a, b = (train_classifier(x, y, flat.mean(0), flat.std(0), epochs=1, steps_per_epoch=4, seed=s) for s in (1, 2))
    clip = np.concatenate([x[0], x[3]])
    one = Ensemble([a])
    assert one.predict_clip(clip)[0] == a.predict_clip(clip)[0]
    np.testing.assert_allclose(one.predict_clip(clip)[1], a.predict_clip(clip)[1], rtol=0, atol=1e-7)
    both = Ensemble([a, b])
    probs = both.predict_clip(clip)[1]
    np.testing.assert_allclose(probs, (a.predict_clip(clip)[1] + b.predict_clip(clip)[1]) / 2, rtol=0, atol=1e-7)
    assert both.predict_clip(clip)[0] == both.classes[int(np.argmax(probs))] and abs(probs.sum() - 1) < 1e-6
    window_probs = both.probabilities(x[:6])
    assert window_probs.shape == (6, 3)
    assert list(both.predict(x[:6])) == [both.classes[i] for i in window_probs.argmax(1)]
    np.testing.assert_array_equal(both.embed(x[:2]), a.embed(x[:2]))  # FMD: the first member's space
    acc = both.accuracy(x, y)
    assert acc["n"] == 90 and set(acc["per_class"]) == {"slow", "mid", "fast"}
    other = train_classifier(x[:60], np.where(y[:60] == "fast", "mid", y[:60]), flat.mean(0), flat.std(0),
                             epochs=1, steps_per_epoch=2, seed=0)  # fmt: skip
    with pytest.raises(ValueError, match="ensemble members differ"):
        Ensemble([a, other])
    with pytest.raises(ValueError, match="at least one classifier"):
        Ensemble([])


def test_judges_are_trained_once_and_loaded(tmp_path: Path) -> None:
    """train_judges saves one file per judge and seed plus judges.json; load_judges gives the same verdicts."""
    from reslgan.evaluate.judges import load_judges, train_judges

    rng = np.random.default_rng(5)
    x, y = separable_windows(90, 32, rng)
    cols = {"style": y, "action": np.where(y == "fast", "run", "walk")}
    windows = {split: (x, cols) for split in ("train", "val", "test")}
    flat = x.reshape(-1, 66)
    cfg = {"judge_seeds": [3, 4], "classifier_epochs": 1, "classifier_steps_per_epoch": 3, "classifier_batch_size": 16,
           "classifier_lr": 1e-3, "classifier_patience": 1, "classifier_width": 16}  # fmt: skip
    trained = train_judges(windows, flat.mean(0), flat.std(0), cfg, tmp_path, lambda _: None, fps=FPS)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "action-1.pt", "action.pt", "judges.json", "style-1.pt", "style.pt", "style_pose-1.pt", "style_pose.pt"]
    assert [m.meta["seed"] for m in trained.style.members] == [3, 4]
    loaded = load_judges(tmp_path)
    assert loaded.seeds == [3, 4] and loaded.fps == FPS and loaded.accuracy["style"]["seeds"] == [3, 4]
    clip = np.concatenate([x[1], x[4]])
    for name in ("style", "style_pose", "action"):
        np.testing.assert_array_equal(getattr(loaded, name).predict_clip(clip)[1],
                                      getattr(trained, name).predict_clip(clip)[1])  # fmt: skip
    with pytest.raises(ValueError, match="no trained judges here"):
        load_judges(tmp_path / "nothing")
    with pytest.raises(ValueError, match="judge_seeds must be distinct"):
        train_judges(windows, flat.mean(0), flat.std(0), {**cfg, "judge_seeds": [1, 1]}, tmp_path, print, FPS)


def test_classifier_accepts_any_length() -> None:
    model = MotionClassifier(3)
    for t in (1, 7, 240):
        assert model(torch.zeros(2, t, 66)).shape == (2, 3)


def test_tables_format_numbers() -> None:
    assert format_value(math.nan) == "n/a" and format_value(np.float32(0.123456)) == "0.1235"
    assert format_value(np.int64(3)) == "3" and format_value(np.bool_(True)) == "True"
    table = markdown_table([{"a": 1, "b": "x|y"}], ["a", "b"])
    assert table.splitlines() == ["| a | b |", "|---|---|", "| 1 | x\\|y |"]
    env = {"device": "cpu", "cpu_threads": 1, "torch": "x", "python": "3", "total_s": 1.0}
    summary = EvaluationSummary([], [], {}, "t <1>", ["old"], [], 60.0, [], env, 0.0, 0.0, ["low & bad"])
    page = render_report(summary, figures=[], gifs=[], data_counts=[], configs=[])  # the template escapes text
    assert "t &lt;1&gt;" in page and "low &amp; bad" in page and "t <1>" not in page


# ------------------------------------------------------------------------------------------------ end to end


def test_evaluate_writes_every_output(evaluated: Path) -> None:
    names = ("metrics.parquet", "summary.md", "summary.csv", "headline.csv", "report.html", "classifiers/style.pt",
             "classifiers/style_pose.pt", "classifiers/action.pt", "figures/fig7_ablation.png",
             "figures/metrics_by_method.png", "figures/training_curves.png")  # fmt: skip
    for name in names:
        assert (evaluated / name).is_file() and (evaluated / name).stat().st_size > 0, name
    for style in ("tired", "zombie"):
        for fig in ("fig5_time", "fig6_spectrum", "fig8_feet"):
            assert (evaluated / "figures" / f"{fig}_{style}.png").is_file(), (fig, style)
    bvhs = sorted(p.relative_to(evaluated / "samples").parts[0] for p in (evaluated / "samples").rglob("*.bvh"))
    assert set(bvhs) == {"input", "reslgan", "no_recon", "with_refine", "identity", "offset", "gram"}
    assert len(list((evaluated / "samples").rglob("*.gif"))) == 1
    html = (evaluated / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 7 and "data:image/gif;base64," in html
    assert "Configuration" in html and "note: test" in html and "test_windows" in html
    summary = (evaluated / "summary.md").read_text()
    assert "style classifier:" in summary and "style_pose classifier:" in summary and "action classifier:" in summary
    assert "## Headline" in summary and "walk+turn" in summary and "skating_real" in summary
    assert not list(evaluated.rglob(".*tmp*")), "temporary files left behind"


def test_evaluate_tables_per_style_strength_and_pace(evaluated: Path) -> None:
    import csv

    def rows(name: str) -> list[dict]:
        with open(evaluated / name, newline="") as fh:
            return list(csv.DictReader(fh))

    per_style = rows("per_style.csv")
    assert {(r["style"], r["method"]) for r in per_style if r["group"] == "all"} >= {
        (s, m) for s in ("tired", "zombie") for m in ("reslgan", "identity", "offset")}
    ident = [r for r in per_style if r["method"] == "identity" and r["group"] == "all"]
    assert all(float(r["FMD_vs_identity"]) == 1.0 for r in ident)
    strength = {(float(r["strength"]), r["group"]): r for r in rows("strength.csv")}
    assert {s for s, _ in strength} == {0.0, 0.5, 1.0, 1.5}
    # strength 0 is the input itself (then IK and the foot fix): its jitter is the input's
    assert float(strength[(0.0, "all")]["jitter_ratio"]) == pytest.approx(1.0, abs=0.05)
    pace = rows("pace.csv")
    assert {r["style"] for r in pace} == {"tired", "zombie"}
    for r in pace:
        assert 0.25 <= float(r["pace"]) <= 4.0 and float(r["path_err_m"]) < 0.05
    summary = (evaluated / "summary.md").read_text()
    assert "## Per style, walks and turns" in summary and "## Style strength" in summary and "--pace style" in summary


def test_saved_judges_load_and_judge_files(evaluated: Path, capsys) -> None:
    from reslgan.cli import EXIT_BAD_INPUT, main

    pose = load_classifier(evaluated / "classifiers" / "style_pose.pt")
    assert pose.model.channels == "pose" and pose.meta["fps"] == FPS and pose.classes == ["neutral", "tired", "zombie"]
    sample = sorted((evaluated / "samples" / "input").glob("*.bvh"))[0]
    assert main(["judge", "--classifier", str(evaluated / "classifiers" / "style.pt"), str(sample)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1].split("\t")
    assert line[0] == str(sample) and line[1] in ("neutral", "tired", "zombie") and len(line[2].split()) == 6
    # the evaluation's judge: the ensemble of its seeds, the same verdict as its metrics row for this input
    assert main(["judge", "--judges", str(evaluated / "classifiers"), "--kind", "style_pose", str(sample)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert "style judge of 3 classifier(s) (pose channels)" in out[0]
    members = [str(evaluated / "classifiers" / f) for f in ("style_pose.pt", "style_pose-1.pt", "style_pose-2.pt")]
    assert main(["judge", *(a for m in members for a in ("--classifier", m)), str(sample)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == out[-1]  # the folder's judge is its three files
    assert main(["judge", str(sample)]) == EXIT_BAD_INPUT  # neither --judges nor --classifier: one clear error
    assert "give --classifier FILE" in capsys.readouterr().err


def test_evaluate_loads_judges_trained_beforehand(evaluated: Path, tmp_path: Path) -> None:
    """evaluate(judges_dir=...) grades with those judges (the workflow trains them once) and refuses another fps."""
    import json
    import shutil

    from reslgan.evaluate.run import evaluate

    root = evaluated.parent
    shards, stores = root / "shards", [root / "store.h5"]
    models = {"full": root / "models" / "gan_full.npz"}
    cfg = {"methods": ["reslgan", "identity"], "classifier_epochs": 3, "classifier_steps_per_epoch": 15,
           "sample_gif_styles": 0, "strengths": [1.0], "pace_table": False, "device": "cpu"}  # fmt: skip
    out = evaluate(shards / "index.parquet", shards / "stats.npz", stores, models, root / "models" / "refine.pt",
                   tmp_path / "eval", cfg, seed=1, progress=False, judges_dir=evaluated / "classifiers")  # fmt: skip
    assert not (out / "classifiers").exists()
    summary = (out / "summary.md").read_text()
    assert f"judges loaded from {evaluated / 'classifiers'} (seeds [0, 1, 2])" in summary
    # the same judges, the same verdicts as the evaluation that trained them
    mine, theirs = (pq.read_table(p / "metrics.parquet").to_pandas() for p in (out, evaluated))
    key = ["method", "style", "clip"]
    joined = mine[mine.method == "reslgan"].merge(theirs, on=key, suffixes=("", "_t"))
    assert len(joined) and (joined.pred_style == joined.pred_style_t).all()
    other = tmp_path / "judges_30"
    shutil.copytree(evaluated / "classifiers", other)
    meta = json.loads((other / "judges.json").read_text())
    (other / "judges.json").write_text(json.dumps({**meta, "fps": 60.0}))
    with pytest.raises(ValueError, match="judges were trained at 60 fps but the models run at 30 fps"):
        evaluate(shards / "index.parquet", shards / "stats.npz", stores, models, root / "models" / "refine.pt",
                 tmp_path / "eval2", cfg, progress=False, judges_dir=other)  # fmt: skip


def test_evaluate_metrics_rows(evaluated: Path) -> None:
    table = pq.read_table(evaluated / "metrics.parquet").to_pylist()
    methods = {r["method"] for r in table}
    assert methods == {"reslgan", "no_recon", "with_refine", "identity", "offset", "gram", "real"}
    inputs = sorted({r["clip"] for r in table if r["method"] == "identity"})
    assert inputs and all(c.startswith("neutral_") for c in inputs)
    for method in ("reslgan", "no_recon", "with_refine", "identity", "offset"):
        rows = [r for r in table if r["method"] == method]
        assert sorted({(r["clip"], r["style"]) for r in rows}) == sorted(
            (c, s) for c in inputs for s in ("tired", "zombie")
        )
    first_walk = min(c for c in inputs if "walk" in c)
    assert {r["clip"] for r in table if r["method"] == "gram"} == {first_walk}  # gram_max_clips: 1, walks first
    for r in table:
        assert r["error"] == "", r
        assert r["export_bone_err_max"] <= 1e-6, r
        assert r["frames"] > 0 and 0.0 <= r["skating_ratio"] <= 1.0
        assert r["pred_style"] in ("neutral", "tired", "zombie") and r["pred_action"] in ("walk", "run")
        assert r["pred_style_pose"] in ("neutral", "tired", "zombie") and r["jitter"] > 0
        assert r["group"] == ("run" if r["action"] == "run" else "walk+turn")
        if r["method"] != "real":
            assert r["ms"] > 0 and r["fps"] > 0 and np.isfinite(r["spectral_dist"]) and np.isfinite(r["gram_dist"])
            assert r["jitter_ratio"] == pytest.approx(r["jitter"] / r["jitter_input"])
    for r in table:
        if r["method"] == "identity":
            # the input exported through IK (float32 store -> float64): the same motion to micrometres
            for c in ("traj_err_m", "traj_end_err_m", "turn_vel_err", "fwd_vel_err", "side_vel_err", "joint_vel_err"):
                assert r[c] < 1e-4, (c, r)
            assert r["jitter_ratio"] == pytest.approx(1.0, abs=1e-3)
            assert r["skating_ratio"] == r["skating_input"]
            assert r["raw_bone_err_max"] < 1e-3  # retargeted input: canonical lengths up to float32 storage
        if r["method"] in ("reslgan", "offset"):
            # the root is kept by design: the path is the input's (IK and the foot fix never move the hips)
            assert r["traj_end_err_m"] < 1e-4 and r["traj_err_m"] < 1e-4, r
        if r["method"] == "real":
            assert math.isnan(r["traj_err_m"]) and math.isnan(r["jitter_ratio"])
    # Summary: one row per method x style plus an "all" row per method, FMD finite for the generated methods.
    import csv

    with open(evaluated / "summary.csv") as fh:
        summary = list(csv.DictReader(fh))
    overall = {r["method"]: r for r in summary if r["style"] == "all" and r["group"] == "all"}
    assert set(overall) == {"reslgan", "no_recon", "with_refine", "identity", "offset", "gram", "real"}
    assert {r["group"] for r in summary if r["style"] == "all"} == {"walk+turn", "run", "all"}
    assert float(overall["identity"]["traj_err_m"]) < 1e-4
    for m in ("reslgan", "identity", "real"):
        assert np.isfinite(float(overall[m]["FMD"])) and 0.0 <= float(overall[m]["SRA"]) <= 1.0
        assert 0.0 <= float(overall[m]["SRA_pose"]) <= 1.0


def test_gram_style_distance_is_zero_to_itself_and_computed_once() -> None:
    from reslgan.evaluate import baselines
    from reslgan.train.models import RefineConfig, RefineNet

    torch.manual_seed(0)
    net = RefineNet(RefineConfig(channels=(8, 8))).eval()
    rng = np.random.default_rng(0)
    mean, std = rng.normal(size=66).astype(np.float32), rng.uniform(0.5, 2, 66).astype(np.float32)
    exemplars = [rng.normal(size=(32, 66)) for _ in range(3)]
    clip = rng.normal(size=(45, 66))
    style = baselines.GramStyle(net, mean, std, exemplars)
    assert style.distance(clip) == pytest.approx(baselines.gram_style_distance(net, mean, std, clip, exemplars))
    assert baselines.GramStyle(net, mean, std, exemplars[:1]).distance(exemplars[0]) == pytest.approx(0.0, abs=1e-6)
    assert style.distance(exemplars[0]) < style.distance(clip)


def test_inputs_fall_back_to_val_and_real_clips_to_other_splits(tmp_path: Path) -> None:
    from reslgan.data.clips import Clip, write_store
    from reslgan.evaluate.select import data_counts, real_clips, select_inputs

    def clip(name: str, style: str) -> Clip:
        return Clip(name, np.zeros((4, 66)), np.zeros((4, 21, 3)), np.zeros((4, 4)), np.zeros(3), FPS,
                    {"style": style, "action": "walk"})  # fmt: skip

    write_store([clip("n1", "neutral"), clip("n2", "neutral"), clip("t1", "tired")], tmp_path / "s.h5")
    index = {
        "clip": np.array(["n1", "n1", "n2", "t1"]),
        "style": np.array(["neutral", "neutral", "neutral", "tired"]),
        "split": np.array(["val", "val", "train", "train"]),
    }
    inputs = select_inputs(index, [tmp_path / "s.h5"], "neutral", None)
    assert [c.name for c in inputs.clips] == ["n1"] and inputs.split == "val"
    assert "test split has no 'neutral' clips" in inputs.notes[0]
    real = real_clips(index, [tmp_path / "s.h5"], ["neutral", "tired", "zombie"])
    assert {s: (split, [c.name for c in cs]) for s, (split, cs) in real.items()} == {
        "neutral": ("val", ["n1"]), "tired": ("train", ["t1"])}  # fmt: skip
    counts = {r["style"]: r for r in data_counts(index)}
    assert counts["neutral"]["val_windows"] == 2 and counts["neutral"]["val_clips"] == 1
    assert counts["all"]["train_clips"] == 2 and counts["all"]["test_windows"] == 0
    with pytest.raises(ValueError, match="no 'zombie' clips in the val split"):
        select_inputs(index, [tmp_path / "s.h5"], "zombie", None)
    tuned = select_inputs(index, [tmp_path / "s.h5"], "neutral", None, split="train")  # tuning on another split
    assert [c.name for c in tuned.clips] == ["n2"] and tuned.split == "train" and not tuned.notes
    with pytest.raises(ValueError, match="evaluate.split must be one of train, val, test"):
        select_inputs(index, [tmp_path / "s.h5"], "neutral", None, split="holdout")


def test_config_defaults_and_unknown_keys() -> None:
    from reslgan.common import config
    from reslgan.evaluate.run import resolve_config

    defaults = config.preset_file("evaluate")
    cfg = resolve_config({"gram_iterations": 7})
    assert cfg["gram_iterations"] == 7 and cfg["gram_max_clips"] == defaults["gram_max_clips"] == 5
    assert cfg["fix_feet"] is True and cfg["split"] == "test"
    with pytest.raises(ValueError, match=r"unknown evaluate config key 'evaluate\.gram_max_clip'"):
        resolve_config({"gram_max_clip": 3})
    with pytest.raises(ValueError, match="unknown method"):
        resolve_config({"methods": ["reslgan", "cyclegan"]})


def test_low_style_accuracy_is_a_loud_warning(tmp_path: Path) -> None:
    from reslgan.evaluate.report import EvaluationSummary, summary_markdown, write_report

    acc = {"n": 40, "accuracy": 0.55, "balanced_accuracy": 0.5, "classes": ["neutral", "old"],
           "per_class": {"neutral": {"n": 40, "accuracy": 0.55}}, "no_test_windows": ["old"]}  # fmt: skip
    env = {"device": "cpu", "cpu_threads": 1, "torch": "x", "python": "3", "total_s": 1.0}
    summary = EvaluationSummary([], [], {"style": acc}, "1 clip", ["old"], ["identity"], 60.0, [], env, 0.0, 0.0, [])
    text = summary_markdown(summary)
    assert "> **WARNING: STYLE CLASSIFIER ACCURACY 55.0% IS BELOW 80%" in text
    assert "no test windows for: old" in text
    page = write_report(tmp_path / "r.html", summary, figures=[], gifs=[], data_counts=[], configs=[]).read_text()
    assert '<div class="warning">' in page and "no test windows" in page
