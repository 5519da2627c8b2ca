"""The three source kinds, each producing the same catalogue (see reslgan.data.dataset).

- ``cmu``: download the configured CMU trials (URL template or local mirror), capture rates from the
  CMU index (trials captured at 60 fps although the BVH says 120), labels from the config.
- ``public``: the files of public GitHub repositories pinned in a table (repository, commit, path, sha256; by
  default ``reslgan/common/presets/public_mocap.tsv``, the files config/shared.yaml reads), fetched and verified, then
  catalogued like a local folder with that table as its labels.
- ``bvh_dir``: any local folder plus a labels table (TSV/CSV: path, action, style, subject, skeleton).
- ``synthetic``: procedural clips on the CMU 31-joint skeleton, written as BVH first so the rest of the
  pipeline runs exactly as on real data.
"""

from __future__ import annotations

from pathlib import Path

from reslgan.data import cmu_index, download
from reslgan.common.atomic import write_tsv
from reslgan.data.dataset import CATALOG_FIELDS, REJECT_FIELDS, catalog_from_table

#: The packaged pinned table (``tools/pin_public_data.py`` writes it).
PINNED_TABLE = "public_mocap.tsv"


def _select(styles: list[str] | None, style: str, file: str) -> dict | None:
    """The 'select' reject of a file whose style the config's ``styles`` leaves out (None when it is kept)."""
    if styles is None or style in styles:
        return None
    return {"file": file, "stage": "select", "reason": f"style {style!r} not in config styles"}


def cmu_catalog(
    cfg: dict, raw_dir: Path, catalog_path: Path, rejects_path: Path, lock_path: Path, on_bad_input: str = "skip",
    styles: list[str] | None = None,
) -> int:  # fmt: skip
    """Download ``cfg['trials']`` (dicts with trial, action, style) and write the catalogue; returns its size.

    Trials of a style not in ``styles`` (the config key; None: all) are not downloaded and are listed as rejects.
    """
    kept_out = [r for t in cfg["trials"] if (r := _select(styles, str(t["style"]), str(t["trial"])))]
    trials = {str(t["trial"]): t for t in cfg["trials"] if _select(styles, str(t["style"]), "") is None}
    index = cmu_index.load_cmu_index(cfg["index_csv"]) if cfg.get("index_csv") else None
    results = download.download_trials(
        list(trials), cfg["source"], Path(raw_dir), Path(lock_path), on_bad_input=on_bad_input,
        timeout=float(cfg.get("timeout_s", 30)), retries=int(cfg.get("retries", 4)),
    )  # fmt: skip
    rows, rejects = [], kept_out
    for result in results:
        spec = trials.get(result["trial"]) or trials[_find(trials, result["trial"])]
        if result["status"] == "rejected":
            rejects.append({"file": result["url"] or result["trial"], "stage": "download", "reason": result["reason"]})
            continue
        rows.append(
            {"clip": f"cmu__{result['trial']}", "path": str(Path(result["path"]).resolve()),
             "action": spec["action"], "style": spec["style"],
             "subject": f"cmu{cmu_index.parse_trial_id(result['trial'])[0]:02d}",
             "skeleton": spec.get("skeleton", "auto"), "fps": f"{cmu_index.capture_fps(result['trial'], index):g}"}
        )  # fmt: skip
    write_tsv(catalog_path, rows, CATALOG_FIELDS)
    write_tsv(rejects_path, rejects, REJECT_FIELDS)
    return len(rows)


def pinned_table(cfg: dict) -> Path:
    """The pinned table of ``source: public``: config ``download.files``, or the packaged one when empty."""
    from reslgan.common.config import PRESET_DIR

    return Path(cfg["files"]) if cfg.get("files") else PRESET_DIR / PINNED_TABLE


def public_catalog(cfg: dict, raw_dir: Path, catalog_path: Path, rejects_path: Path,
                   styles: list[str] | None = None) -> int:  # fmt: skip
    """Fetch the pinned files of ``cfg`` (the ``download`` section: ``files``, ``github_raw``, ``timeout_s``,
    ``retries``) into ``raw_dir`` and write their catalogue; returns its size. Files of a style not in ``styles``
    are not fetched and are listed as rejects."""
    from reslgan.data.dataset import read_table

    table = pinned_table(cfg)
    wanted = [r for r in read_table(table) if styles is None or r["style"] in styles]
    download.download_pinned(wanted, str(cfg["github_raw"]), Path(raw_dir), timeout=float(cfg.get("timeout_s", 30)),
                             retries=int(cfg.get("retries", 4)))  # fmt: skip
    rows, kept_out = catalog_from_table(table, Path(raw_dir), styles=styles)
    write_tsv(catalog_path, rows, CATALOG_FIELDS)
    write_tsv(rejects_path, kept_out, REJECT_FIELDS)
    return len(rows)


def dir_catalog(cfg: dict, catalog_path: Path, rejects_path: Path, styles: list[str] | None = None) -> int:
    """Catalogue a ``bvh_dir`` source from its labels table; returns the catalogue size."""
    rows, kept_out = catalog_from_table(
        Path(cfg["labels"]), Path(cfg["root"]) if cfg.get("root") else None, styles=styles,
        style_map=cfg.get("style_map"), skeleton_aliases=cfg.get("skeleton_aliases"),
    )  # fmt: skip
    write_tsv(catalog_path, rows, CATALOG_FIELDS)
    write_tsv(rejects_path, kept_out, REJECT_FIELDS)
    return len(rows)


def synthetic_catalog(
    cfg: dict, raw_dir: Path, catalog_path: Path, rejects_path: Path, seed: int, styles: list[str] | None = None
) -> int:
    """Write the synthetic clips as BVH, then catalogue them like any local folder (``styles`` filters the same way)."""
    from reslgan.data import synthetic

    synthetic.write_dataset(Path(raw_dir), cfg, seed=seed)
    return dir_catalog({"labels": str(Path(raw_dir) / "labels.tsv")}, catalog_path, rejects_path, styles)


def _find(trials: dict, trial_id: str) -> str:
    """The config key of a trial id written differently (e.g. '7_1' for '07_01')."""
    for key in trials:
        if cmu_index.format_trial_id(*cmu_index.parse_trial_id(key)) == trial_id:
            return key
    raise KeyError(trial_id)
