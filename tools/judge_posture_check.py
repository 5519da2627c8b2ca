"""Do the judges read a performer's posture? Real styled test clips, shifted by one neutral clip's own posture.

Each neutral walk or turn has a posture of its own (``posture.performer_offsets``: its mean pose against the
speed-nearest windows of the other neutral clips). Adding that offset to the pose channels of REAL styled
test-split walks and turns, and judging them with the evaluation's judges, says how far the verdict follows the
performer's posture rather than the style: a judge that calls real old walks "neutral" once they stand like a
given performer will call any model's stylisation of that performer neutral too.

    python tools/judge_posture_check.py                        # data/shared, results/judges
    python tools/judge_posture_check.py --performer cmu__mb2010__12_01 --performer styled__bandai2__...
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np

from reslgan.data.clips import load_clips
from reslgan.data.features import N_POSE
from reslgan.data.shards import load_windows
from reslgan.evaluate.judges import load_judges
from reslgan.inference.pace import WALK_ACTIONS
from reslgan.inference.posture import performer_offsets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=Path("data/shared"), help="data folder (shards/, clips/)")
    parser.add_argument("--judges", type=Path, default=Path("results/judges"), help="the judges' folder")
    parser.add_argument("--performer", action="append", help="neutral clip whose posture is added (repeatable; "
                        "default: the test split's neutral walks and turns not from Bandai-2, and two Bandai-2 ones)")
    args = parser.parse_args()
    windows, cols = load_windows(args.data / "shards" / "index.parquet")
    style, action, clip, split = (np.asarray(cols[k]).astype(str) for k in ("style", "action", "clip", "split"))
    walks = np.isin(action, WALK_ACTIONS)
    neutral = (style == "neutral") & walks & np.isin(split, ["train", "test"])
    names = np.unique(clip[neutral])
    offsets = dict(zip(names, performer_offsets(windows[neutral], clip[neutral]), strict=True))
    test_neutral = sorted(set(clip[neutral & (split == "test")]))
    chosen = args.performer or ([n for n in test_neutral if "bandai2" not in n]
                                + [n for n in test_neutral if "bandai2" in n][:2])  # fmt: skip
    unknown = [n for n in chosen if n not in offsets]
    if unknown:
        raise SystemExit(f"error: not a neutral train or test walk/turn clip: {', '.join(unknown)}")
    judges = load_judges(args.judges)
    styled = set(clip[(split == "test") & (style != "neutral") & walks])
    clips = load_clips(sorted((args.data / "clips").glob("batch_*.h5")), styled)
    truth = {c: s for c, s in zip(clip, style, strict=True)}
    print(f"{len(clips)} real styled test walks and turns; judges {args.judges}")
    for name in [None, *chosen]:
        shift = np.zeros(N_POSE) if name is None else offsets[name]
        right = {"style": 0, "style_pose": 0}
        said: collections.Counter = collections.Counter()
        for c in clips:
            features = c.features.copy()
            features[:, :N_POSE] += shift
            for kind in right:
                verdict = getattr(judges, kind).predict_clip(features)[0]
                right[kind] += verdict == truth[c.name]
                if kind == "style":
                    said[verdict] += 1
        size = np.linalg.norm(shift.reshape(-1, 3), axis=1).mean() * 100
        print(f"{name or 'unshifted':>48} ({size:4.1f} cm/joint): style {right['style'] / len(clips):.2f}, pose-only "
              f"{right['style_pose'] / len(clips):.2f}; style judge says {dict(said.most_common(3))}")  # fmt: skip


if __name__ == "__main__":
    main()
