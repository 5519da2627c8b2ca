"""Build the Blender add-on zip (``make blender-addon``): ``dist/reslgan_blender.zip``, module ``reslgan_blender``.

It holds the add-on (``blender/reslgan_blender``), and in its ``lib/``: the modules of reslgan that stylizing
imports (found by running the stylize paths in a fresh interpreter: file and in memory, own and canonical rig,
every pace, posture and foot-fix choice, a joint map), the rig files and the bundled model, and PyYAML's pure
Python modules with its licence (Blender's Python has numpy but not PyYAML). No torch, scipy, h5py or pyarrow
module goes in, and the build fails if stylizing imports one. The zip is written atomically, its entries
sorted and dated 1980-01-01, so the same tree gives the same bytes.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ADDON = REPO / "blender" / "reslgan_blender"
PACKAGE = REPO / "reslgan"
FORBIDDEN = ("torch", "scipy", "h5py", "pyarrow", "matplotlib", "pandas")

#: Run in a fresh interpreter: every stylize path the add-on can take; prints the reslgan modules it imported.
PROBE = r"""
import json, sys
import reslgan
from reslgan.mocap import bvh
from reslgan.mocap.own_rig import rig_roles  # noqa: F401  (the add-on's rig report)
from reslgan.mocap.retarget import FAMILIES, RetargetError  # noqa: F401

src, joint_map = sys.argv[1:3]
model = reslgan.load_model()
motion = bvh.read(src)
for options in ({}, {"pace": "style", "posture": "keep", "fix_feet": False, "strength": 0.5},
                {"rig": "canonical", "skeleton": joint_map}):
    reslgan.stylize_motion(motion, model.styles[0], model=model, **options)
loaded = sorted({m.split(".")[0] for m in sys.modules} & set(sys.argv[3].split(",")))
files = sorted(m.__file__ for name, m in sys.modules.items() if name.split(".")[0] == "reslgan" and m.__file__)
print(json.dumps({"files": files, "loaded": loaded}))
"""


def stylize_modules() -> list[Path]:
    """The reslgan module files a fresh interpreter imports to stylize (a synthetic walk on the CMU skeleton)."""
    from reslgan.data import synthetic
    from reslgan.mocap import bvh, retarget

    with tempfile.TemporaryDirectory() as tmp:
        src, joint_map = Path(tmp) / "walk.bvh", Path(tmp) / "map.yaml"
        bvh.write(synthetic.generate_clip("neutral", "walk", seed=1, seconds=2.5), src)
        joint_map.write_text("".join(f"{k}: {v}\n" for k, v in retarget.FAMILIES["cmu_mb2010_31j"].items()))
        proc = subprocess.run([sys.executable, "-c", PROBE, str(src), str(joint_map), ",".join(FORBIDDEN)],
                              capture_output=True, text=True, check=False, cwd=tmp)  # fmt: skip
    if proc.returncode != 0:
        raise SystemExit(f"error: the stylize probe failed:\n{proc.stderr[-3000:]}")
    found = json.loads(proc.stdout.splitlines()[-1])
    if found["loaded"]:
        raise SystemExit(f"error: stylizing imports {', '.join(found['loaded'])}, which Blender's Python lacks")
    files = [Path(f).resolve() for f in found["files"]]
    outside = [f for f in files if not f.is_relative_to(PACKAGE)]
    if outside:
        raise SystemExit(f"error: reslgan modules imported from outside {PACKAGE}: {outside}")
    return files


def pyyaml_files() -> list[tuple[Path, str]]:
    """PyYAML's pure-Python modules and its licence, as (file, name in lib/)."""
    import yaml

    root = Path(yaml.__file__).resolve().parent
    out = [(f, f"yaml/{f.name}") for f in sorted(root.glob("*.py"))]
    licence = [f for f in importlib.metadata.files("PyYAML") or [] if f.name in ("LICENSE", "LICENSE.txt")]
    if not licence:
        raise SystemExit("error: PyYAML's LICENSE not found in its installed metadata")
    out.append((Path(licence[0].locate()).resolve(), "yaml/LICENSE"))
    return out


def entries() -> list[tuple[Path, str]]:
    """Every (file, name in the zip), sorted by name."""
    items = [(f, f"reslgan_blender/{f.name}") for f in sorted(ADDON.glob("*.py"))]
    modules = stylize_modules()
    data = sorted((PACKAGE / "mocap" / "rigs").glob("*.yaml")) + [PACKAGE / "inference" / "model.npz"]
    for f in modules + data:
        items.append((f, f"reslgan_blender/lib/reslgan/{f.relative_to(PACKAGE).as_posix()}"))
    items += [(f, f"reslgan_blender/lib/{name}") for f, name in pyyaml_files()]
    return sorted(set(items), key=lambda item: item[1])


def build(out: Path) -> list[str]:
    """Write the add-on zip to ``out`` (atomically); returns its entry names."""
    from reslgan.common.atomic import atomic_output

    items = entries()
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path, name in items:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())
    return [name for _, name in items]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", default=str(REPO / "dist" / "reslgan_blender.zip"), help="the zip to write")
    args = parser.parse_args(argv)
    names = build(Path(args.output))
    size = Path(args.output).stat().st_size
    modules = sum(1 for n in names if n.startswith("reslgan_blender/lib/reslgan/") and n.endswith(".py"))
    print(f"{args.output}: {len(names)} files, {size / 1e6:.1f} MB ({modules} reslgan modules, the bundled model, "
          "PyYAML); install it in Blender: Edit > Preferences > Add-ons > Install from Disk")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
