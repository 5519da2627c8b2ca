"""Write reslgan/common/presets/public_mocap.tsv, the pinned table of the public files ``source: public`` downloads.

Each row is one BVH file of a public GitHub repository, pinned by repository, commit, path, sha256 and size,
with the labels the catalogue needs (action, style, subject, skeleton, fps). The rows come from a MANIFEST.tsv in
the layout of ../shared/mocap/MANIFEST.tsv (the files config/shared.yaml reads), and the skeleton names go through
config/shared.yaml's ``bvh_dir.skeleton_aliases``, so ``source: public`` trains on the same files, read the same
way. Run: python tools/pin_public_data.py [MANIFEST.tsv] [OUT.tsv]
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
#: Columns of the pinned table, from the manifest's columns of the same meaning.
COLUMNS = {"path": "relpath", "repo": "source_repo", "commit": "source_commit", "source_path": "source_path",
           "sha256": "sha256", "size": "size_bytes", "action": "action", "style": "style", "subject": "subject",
           "skeleton": "skeleton", "fps": "fps"}  # fmt: skip


def pin(manifest: Path, out: Path) -> int:
    with open(manifest, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    missing = sorted(set(COLUMNS.values()) - set(rows[0]))
    if missing:
        raise SystemExit(f"{manifest}: no column(s) {', '.join(missing)}")
    aliases = yaml.safe_load((REPO / "config" / "shared.yaml").read_text())["bvh_dir"]["skeleton_aliases"]
    with open(out, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, delimiter="\t", lineterminator="\n")
        writer.writerow(COLUMNS)
        for row in rows:  # the manifest's order, so the catalogue (and the shards) come out in the same order
            row = {**row, "skeleton": aliases.get(row["skeleton"], row["skeleton"])}
            writer.writerow([row[c] for c in COLUMNS.values()])
    return len(rows)


if __name__ == "__main__":
    manifest = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO.parent / "shared" / "mocap" / "MANIFEST.tsv"
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else REPO / "reslgan" / "common" / "presets" / "public_mocap.tsv"
    print(f"{out}: {pin(manifest, out)} pinned files")
