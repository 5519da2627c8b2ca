import os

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


wildcard_constraints:
    batch=r"\d+",
    variant="|".join(VARIANTS),


def gpu_resources(stage):
    """Resources of a training rule: one GPU when the machine has one (see README), memory from config."""
    return {"gpu": int(config["gpu"]), "mem_mb": int(config[stage]["mem_mb"])}
