"""Release files: a trained model written with a record of where it came from (the workflow's ``release_model``).

Why a record: the model that ships (``reslgan.inference.bundled``: what stylize uses when no model file is
given) must say what it was trained on and under which licence, the commit, the training config and the
workflow target that made it (``ModelRecord.extra["release"]``). The file is never written by hand: the target
``results/release/model.npz`` writes it from the selected default model, and ``make bundle-model`` copies that
file into the package. torch-free (numpy only). May import ``common``, ``data`` and ``inference``.
"""

from __future__ import annotations

import os
from pathlib import Path

from reslgan.inference.bundled import RELEASE_TARGET

#: What a release record holds (``reslgan.inference.bundled.release_record``).
RELEASE_FIELDS = ("data", "licence", "commit", "config", "target")


def write_release(model: str | os.PathLike, out: str | os.PathLike, *, data: dict, licence: str, commit: str,
                  config: dict) -> Path:  # fmt: skip
    """``model`` (a trained model file, its add-style part included) written to ``out`` with a release record:
    ``data`` (what it was trained on), ``licence`` (of that data, which the model inherits), ``commit`` and
    ``config`` (the resolved training config). ValueError naming the file when ``model`` holds no add-style part
    (the bundled model can learn new styles too)."""
    from reslgan.inference.model_file import load_adaptable, save_model

    record, generator, refine, adaptation = load_adaptable(model)
    record.extra = {**record.extra, "release": {"data": data, "licence": licence, "commit": commit,
                                                 "config": config, "target": RELEASE_TARGET}}  # fmt: skip
    return save_model(out, record, generator, refine, adaptation)


def data_summary(index_path: str | os.PathLike) -> dict:
    """What a model was trained on, from its shards' index: the train clips per style and per source folder (the
    folders below the sources' common root), and the split's window count."""
    from reslgan.data.shards import load_index

    cols = load_index(Path(index_path))
    train = cols["split"] == "train"
    clips = dict(zip(cols["clip"][train], zip(cols["style"][train], cols["source"][train], strict=True), strict=True))
    sources = [str(src) for _, src in clips.values()]
    root = os.path.commonpath([os.path.dirname(s) for s in sources]) if sources else ""
    folders: dict[str, int] = {}
    for s in sources:
        folder = os.path.relpath(os.path.dirname(s), root) if root else os.path.dirname(s)
        folders[folder] = folders.get(folder, 0) + 1
    styles: dict[str, int] = {}
    for style, _ in clips.values():
        styles[str(style)] = styles.get(str(style), 0) + 1
    return {"train_clips": len(clips), "train_windows": int(train.sum()),
            "clips_per_style": dict(sorted(styles.items())), "clips_per_folder": dict(sorted(folders.items()))}


def source_commit(where: str | os.PathLike = ".") -> str:
    """The git commit of the checkout at ``where`` (``+dirty`` when it has uncommitted changes to tracked files),
    or ``unknown`` outside a git checkout."""
    import subprocess

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=where, capture_output=True, text=True, check=True).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def make_release(model: str | os.PathLike, index_path: str | os.PathLike, out: str | os.PathLike, *, licence: str,
                 config: dict, where: str | os.PathLike = ".") -> Path:  # fmt: skip
    """The workflow's ``release_model`` rule: ``model`` with a release record (``write_release``) whose data is the
    shards' ``data_summary`` and whose commit is the checkout's at ``where``."""
    return write_release(model, out, data=data_summary(index_path), licence=licence, commit=source_commit(where),
                         config=config)
