# Res-LGAN motion style transfer: download → parse/retarget/features → shards → refine net → GAN → evaluation.
# Run `snakemake -j2 results/eval` (or `make eval`); overlays: --configfile config/ci.yaml | config/shared.yaml.
from snakemake.utils import min_version, validate

min_version("9")


configfile: "config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/data.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/stylize.smk"


rule all:
    input:
        results_path("eval"),
    default_target: True
