import os

from reslgan.train import ADD_STYLE_LR, resolve_config

# Paths and helpers shared by every rule file.
DATA = config["data_dir"]
RESULTS = config["results_dir"]


def data_path(name):
    """A path under the configured data folder."""
    return os.path.join(DATA, name)


def results_path(name):
    """A path under the configured results folder."""
    return os.path.join(RESULTS, name)


N_BATCHES = int(config["data_jobs"])
BATCHES = [f"{k:02d}" for k in range(N_BATCHES)]
VARIANTS = list(config["variants"])
SEEDS = [int(s) for s in config["seeds"]]
# The training config, resolved once (preset, then the train section's keys); each rule gets only its sections, so
# an edit reruns only what uses it (a gan key retrains the GANs, not the refine net).
TRAIN = resolve_config({**config["train"], "fps": config["fps"]})


def train_sections(*names):
    """The resolved training config's ``names`` sections, with the preset's name and the frame rate."""
    return {"preset": TRAIN["preset"], "fps": TRAIN["fps"], **{name: TRAIN[name] for name in names}}


REFINE_CFG = train_sections("refine")
GAN_CFG = train_sections("generator", "discriminator", "gan", "inference")
# A GAN run publishes the snapshot the judges rate best on the val and train walks (gan.select_every > 0, the default):
# its rule needs the judges and the clip stores.
GAN_SELECT_INPUTS = (
    {"judges": results_path("judges"), "stores": expand(data_path("clips/batch_{batch}.h5"), batch=BATCHES)}
    if TRAIN["gan"]["select_every"]
    else {}
)


# The few-shot measurement of add-style (rules/fewshot.smk).
FEWSHOT = config["fewshot"]
FEWSHOT_STYLES = [str(s) for s in FEWSHOT["styles"]]
FEWSHOT_CLIPS = [int(n) for n in FEWSHOT["clips"]]
# the rate itself, not null, is the rule's param: a new default reruns add-style
FEWSHOT_LR = float(FEWSHOT["lr"] or ADD_STYLE_LR)
# one added model per clip count and draw of clips: added_N (draw 0), added_N_dK (draw K: clip order seed + K)
FEWSHOT_ADDED = [f"added_{n}" + (f"_d{k}" if k else "") for n in FEWSHOT_CLIPS for k in range(int(FEWSHOT["draws"]))]


def without_style(cfg, section, style):
    """A rule's training config with ``style`` left out of ``section``'s training."""
    return {**cfg, section: {**cfg[section], "exclude_styles": [style]}}


def fewshot_evaluate_cfg(style):
    """The evaluation of one few-shot style: only that style, the added models beside the trained-in one."""
    methods = ["reslgan", *FEWSHOT_ADDED, "identity", "offset"]
    return {**config["evaluate"], **FEWSHOT["evaluate"], "styles": [style], "methods": methods}


wildcard_constraints:
    batch=r"\d+",
    seed=r"\d+",
    variant="|".join(VARIANTS),


def gpu_resources(mem_key):
    """Resources of a training rule: ``gpu`` GPUs (config) and memory (config resources.<mem_key>)."""
    return {"gpu": int(config["gpu"]), "mem_mb": int(config["resources"][mem_key])}
