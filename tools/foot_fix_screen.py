"""How much of the input's foot contacts each foot-fix setting keeps, and what it costs in jitter and skating.

The neutral walks and turns of one split, stylised into every style of each model; the network runs once per
clip, then every setting of the foot fix's height margin (``footfix.fix_foot_contacts(lift_margin_m=...)``) is
applied to the same output. Contacts kept is the evaluation's metric (``features.contacts_kept``). The
margin (1 cm) was chosen with this on val (docs/results.md, "Tried and dropped").

    python tools/foot_fix_screen.py --split val --model results/models/gan_full.npz \
        --model results/seeds/1/models/gan_full.npz --model results/seeds/2/models/gan_full.npz
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from reslgan.data import features as feat
from reslgan.data.shards import load_index
from reslgan.evaluate import metrics
from reslgan.evaluate.select import select_inputs
from reslgan.inference import footfix, stylize
from reslgan.inference.pace import action_group
from reslgan.train.models import load_trained

#: The settings compared: no height fix (horizontal pins only), and margins in metres.
SETTINGS = {"horizontal only": None, "margin 0": 0.0, "margin 1 cm": 0.01, "margin 2 cm": 0.02}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=Path("data/shared"), help="data folder (shards/, clips/)")
    parser.add_argument("--split", default="val", help="whose walks and turns (default val: never tune on test)")
    parser.add_argument("--model", type=Path, action="append", required=True, help="a model file (repeatable)")
    args = parser.parse_args()
    stores = sorted((args.data / "clips").glob("*.h5"))
    inputs = select_inputs(load_index(args.data / "shards" / "index.parquet"), stores, "neutral", None, args.split)
    clips = [c for c in inputs.clips if action_group(c.action) == "walk+turn"]
    rows: dict[str, list[tuple[float, float, float]]] = {name: [] for name in SETTINGS}
    for path in args.model:
        model = load_trained(path)
        styles = [s for s in model.styles if s != "neutral"]
        for clip in clips:
            p, fps = np.asarray(clip.positions, np.float64), clip.fps
            contacts = feat.foot_contacts(p, fps)
            outs = model.stylize_many([feat.encode(p, fps)] * len(styles), styles, 1.0)
            for out in outs:
                raw = feat.decode(out, fps, feat.root_start(p, fps))
                projected = stylize.finish_clip(p, raw, fps, fix_feet=False).final  # IK onto the skeleton, no fix
                for name, margin in SETTINGS.items():
                    fixed = footfix.fix_foot_contacts(projected, contacts, fps, reference=p,
                                                      lift_margin_m=np.inf if margin is None else margin)
                    rows[name].append((feat.contacts_kept(p, fixed, fps),
                                       metrics.jitter(fixed, fps) / metrics.jitter(p, fps),
                                       metrics.skating(fixed, fps)[0]))
    inputs_skating = np.mean([metrics.skating(np.asarray(c.positions, np.float64), c.fps)[0] for c in clips])
    print(f"{args.split}: {len(clips)} walks and turns x styles x {len(args.model)} model(s); "
          f"inputs' skating {inputs_skating:.3f}")
    print(f"{'foot fix':18s} {'contacts kept (mean, worst)':>28s} {'jitter x':>9s} {'skating':>8s}")
    for name, values in rows.items():
        v = np.array(values)
        print(f"{name:18s} {v[:, 0].mean():>20.3f}, {v[:, 0].min():.3f} {v[:, 1].mean():>9.3f} {v[:, 2].mean():>8.3f}")


if __name__ == "__main__":
    main()
