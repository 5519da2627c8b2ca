# Res-LGAN motion style transfer: download → parse/retarget/features → shards → refine net → GAN → evaluation.
# Run `snakemake -j2 results/eval` (or `make eval`); overlays: --configfile config/ci.yaml | config/shared.yaml.
from snakemake.utils import min_version

from reslgan.common.config import workflow_config

min_version("9")


configfile: "config.yaml"


# Defaults, types and checks come from reslgan/common/presets/*.yaml (the schema, workflow/schemas/config.schema.yaml, is
# generated from them): command-line values are typed by it, then the whole config is validated before any job.
config.update(workflow_config(config))


include: "workflow/rules/common.smk"
include: "workflow/rules/data.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/stylize.smk"
include: "workflow/rules/fewshot.smk"


rule all:
    input:
        results_path("eval"),
    default_target: True
