"""The trained-model file: weights and one typed, versioned metadata record, in a pickle-free ``.npz``.

Why npz and not ``torch.save``: stylizing must work where torch cannot be installed (Blender's Python, a
game engine), and a model file must never run code when read. The file holds plain arrays only, read with
``np.load(..., allow_pickle=False)``: ``generator/<name>`` and ``refine/<name>`` (the torch state_dict keys),
``norm/mean``, ``norm/std`` and ``meta``, a JSON string with ``ModelRecord``'s other fields. What ``reslgan
add-style`` needs to teach a trained model a new style is in the same file (``Adaptation``):
``discriminator/<name>`` (D's weights) and ``adapt/neutral`` / ``adapt/contacts`` / ``adapt/actions`` (a
sample of the neutral train windows, normalised, to stylise while the new style is learnt); stylizing never
reads them.
``FORMAT``/``VERSION`` say what a file is; a reader refuses a newer version instead of misreading it.

Model files of the earlier torch format (``reslgan-gan-v1``, ``.pt``) are read when torch is installed
(``reslgan.train.models.torch_io``); without torch the error says how to convert them.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reslgan.common.atomic import atomic_output

FORMAT = "reslgan-model"
VERSION = 1
#: The torch-era GAN file format (``torch.save`` of state_dicts and a meta dict).
LEGACY_GAN_FORMAT = "reslgan-gan-v1"


@dataclass
class ModelRecord:
    """Everything needed to rebuild and use a trained model besides its weights (training, bench, tests)."""

    styles: list[str]
    mean: np.ndarray  # (66,) float32 feature normalisation
    std: np.ndarray
    fps: float
    generator_config: dict
    refine_config: dict
    discriminator_config: dict = field(default_factory=dict)  # empty: the file holds no D (written before add-style)
    variant: str = "full"
    neutral: str = "neutral"
    refine_window: int = 120
    refine_hop: int = 60
    refine_mode: str = "full"  # reslgan.inference.output.REFINE_MODES
    smooth_sigma_frames: float = 0.0
    paces: dict = field(default_factory=dict)  # style -> walking pace relative to neutral (reslgan.inference.pace)
    config: dict = field(default_factory=dict)  # the resolved training config
    extra: dict = field(default_factory=dict)  # provenance: seed, steps, device, data and refine paths, counts
    kind: str = "gan"
    version: int = VERSION

    def __post_init__(self) -> None:
        self.styles = [str(s) for s in self.styles]
        self.mean = np.asarray(self.mean, dtype=np.float32)
        self.std = np.asarray(self.std, dtype=np.float32)
        self.fps, self.refine_window, self.refine_hop = float(self.fps), int(self.refine_window), int(self.refine_hop)
        self.smooth_sigma_frames = float(self.smooth_sigma_frames)
        self.paces = {str(k): float(v) for k, v in self.paces.items()}

    @classmethod
    def from_meta(cls, meta: dict) -> ModelRecord:
        """The record of a training ``meta`` dict (the keys ``train.gan`` writes; unknown keys go to ``extra``)."""
        names = {f.name for f in dataclasses.fields(cls)}
        known = {k: v for k, v in meta.items() if k in names and k != "extra"}
        # Files written before refine modes existed: no_refine output M, every other variant R(M).
        if not known.get("refine_mode"):
            known["refine_mode"] = "none" if meta.get("variant") == "no_refine" else "full"
        extra = {**dict(meta.get("extra", {})), **{k: v for k, v in meta.items() if k not in names}}
        return cls(**known, extra=extra)

    def to_json(self) -> str:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("mean", "std")}
        return json.dumps({"format": FORMAT, **d}, sort_keys=True, default=_json_default)


def _json_default(x: object) -> object:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON-serialisable in a model record: {type(x).__name__}")


@dataclass
class Adaptation:
    """What a model file keeps for ``reslgan add-style``: D and neutral train windows to stylise."""

    discriminator: dict[str, np.ndarray]  # D's state_dict as arrays
    neutral: np.ndarray  # (N, W, 66) float32 normalised neutral train windows
    contacts: np.ndarray  # (N, W, 4) 0/1 foot contacts of those windows
    actions: np.ndarray  # (N,) str action labels of those windows

    def arrays(self) -> dict[str, np.ndarray]:
        out = {f"discriminator/{k}": np.asarray(v) for k, v in self.discriminator.items()}
        out.update({"adapt/neutral": np.asarray(self.neutral, np.float32),
                    "adapt/contacts": np.asarray(self.contacts, np.uint8),
                    "adapt/actions": np.asarray(self.actions).astype(str)})  # fmt: skip
        return out


def save_model(path: str | Path, record: ModelRecord, generator: dict, refine: dict,
               adaptation: Adaptation | None = None) -> Path:  # fmt: skip
    """Write ``record``, the networks' weights (name -> array) and what add-style needs to ``path`` atomically
    (npz, no pickle)."""
    arrays = {"meta": np.array(record.to_json()), "norm/mean": record.mean, "norm/std": record.std}
    arrays.update({f"generator/{k}": np.asarray(v) for k, v in generator.items()})
    arrays.update({f"refine/{k}": np.asarray(v) for k, v in refine.items()})
    if adaptation is not None:
        arrays.update(adaptation.arrays())
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return Path(path)


def _is_torch_zip(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            return any(n.endswith("data.pkl") for n in z.namelist())
    except (zipfile.BadZipFile, OSError):
        return False


def is_npz_model_file(path: str | Path) -> bool:
    """Whether ``path`` is a readable model file of this (npz) format; False for torch-era and foreign files."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            if fh.read(2) != b"PK" or _is_torch_zip(path):
                return False
    except OSError:
        return False
    try:
        load_model_file(path)
    except (ValueError, OSError):
        return False
    return True


def load_model_file(path: str | Path) -> tuple[ModelRecord, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(record, generator weights, refine weights) of a model file; ValueError naming the file if it is not one."""
    record, arrays = _read(Path(path), skip=("discriminator/", "adapt/"))  # add-style's part: not for stylizing
    if arrays is None:
        return _load_legacy(Path(path))
    return record, _group(arrays, "generator"), _group(arrays, "refine")


def load_adaptable(path: str | Path) -> tuple[ModelRecord, dict[str, np.ndarray], dict[str, np.ndarray], Adaptation]:
    """(record, generator weights, refine weights, ``Adaptation``) of a model file, read once; ValueError naming
    the file when it holds no ``Adaptation`` (a file written before add-style, or a torch-era one)."""
    record, arrays = _read(Path(path))
    if arrays is None or not record.discriminator_config or "adapt/neutral" not in arrays:
        raise ValueError(f"{path}: this model file holds no discriminator and neutral windows (it was written "
                         "before add-style existed); retrain it with this reslgan to add styles to it")  # fmt: skip
    adaptation = Adaptation(_group(arrays, "discriminator"), arrays["adapt/neutral"], arrays["adapt/contacts"],
                            arrays["adapt/actions"])  # fmt: skip
    return record, _group(arrays, "generator"), _group(arrays, "refine"), adaptation


def load_neutral_windows(path: str | Path) -> np.ndarray | None:
    """The normalised neutral windows (N, W, 66) of a model file, read alone (what ``--posture drop`` compares an
    input with); None for a file that holds none (written before add-style)."""
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            return z["adapt/neutral"] if "adapt/neutral" in z.files else None
    except (ValueError, OSError, zipfile.BadZipFile):  # a torch-era file: load_model_file has read it already
        return None


def load_adaptation(path: str | Path) -> Adaptation:
    """The ``Adaptation`` part of a model file (``load_adaptable``)."""
    return load_adaptable(path)[3]


def _group(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    return {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith(prefix + "/")}


def _read(path: Path, skip: tuple[str, ...] = ()) -> tuple[ModelRecord | None, dict[str, np.ndarray] | None]:
    """(record, arrays) of an npz model file, without the arrays whose name starts with one of ``skip``;
    (None, None) for a torch-era file."""
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, not a reslgan model file")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: model file not found") from None
    if _is_torch_zip(path) or not data.startswith(b"PK"):
        return None, None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if not k.startswith(skip)}
    except Exception as exc:  # a truncated or foreign zip
        raise ValueError(f"{path}: not a readable reslgan model file ({exc})") from exc
    if "meta" not in arrays:
        raise ValueError(f"{path}: not a reslgan model file (no 'meta' record)")
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: the model record is not valid JSON ({exc})") from exc
    if meta.pop("format", None) != FORMAT:
        raise ValueError(f"{path}: expected a {FORMAT!r} model file")
    if int(meta.get("version", 0)) > VERSION:
        raise ValueError(f"{path}: model file version {meta['version']} is newer than this reslgan reads ({VERSION}); "
                         "upgrade reslgan")  # fmt: skip
    if meta.get("kind") != "gan":
        raise ValueError(f"{path}: expected a trained GAN model file, found kind {meta.get('kind')!r}")
    return ModelRecord(**meta, mean=arrays["norm/mean"], std=arrays["norm/std"]), arrays


def _load_legacy(path: Path) -> tuple[ModelRecord, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A torch-era file is a torch pickle, which inference never reads: it says how to convert it."""
    raise ValueError(f"{path}: a torch-era model file ({LEGACY_GAN_FORMAT}); convert it where torch is installed "
                     f"(reslgan convert-model {path} -o MODEL.npz) or retrain")
