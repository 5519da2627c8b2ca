# The few-shot measurement of `reslgan add-style` (config `fewshot`, target results/fewshot/summary.md): per style,
# R and G trained without that style, the style added back from N train-split clips of it, and the test split
# evaluated beside the default model, which knew the style from the start.

wildcard_constraints:
    style="|".join(FEWSHOT_STYLES),
    clips=r"\d+",
    draw=r"\d+",


use rule pretrain_refine as pretrain_refine_fewshot with:
    output:
        model=results_path("fewshot/{style}/models/refine.pt"),
        log_csv=results_path("fewshot/{style}/models/refine.log.csv"),
        curve=results_path("fewshot/{style}/models/refine_curve.png"),
    params:
        cfg=lambda wildcards: without_style(REFINE_CFG, "refine", wildcards.style),
        seed=config["seed"],
    log:
        results_path("fewshot/{style}/logs/pretrain_refine.log"),
    benchmark:
        results_path("fewshot/{style}/benchmarks/pretrain_refine.tsv")


use rule train_gan as train_gan_fewshot with:
    input:
        shards=data_path("shards"),
        refine=results_path("fewshot/{style}/models/refine.pt"),
        **GAN_SELECT_INPUTS,
    output:
        model=results_path("fewshot/{style}/models/gan_{variant}.npz"),
        log_csv=results_path("fewshot/{style}/models/gan_{variant}.log.csv"),
        curve=results_path("fewshot/{style}/models/gan_{variant}_curve.png"),
    params:
        cfg=lambda wildcards: without_style(GAN_CFG, "gan", wildcards.style),
        seed=config["seed"],
    log:
        results_path("fewshot/{style}/logs/train_gan_{variant}.log"),
    benchmark:
        results_path("fewshot/{style}/benchmarks/train_gan_{variant}.tsv")


rule add_style_fewshot:
    """Add the left-out style back to its model from N train-split clips of it (`reslgan add-style`)."""
    input:
        shards=data_path("shards"),
        model=results_path("fewshot/{style}/models/gan_full.npz"),
    output:
        model=results_path("fewshot/{style}/models/added_{clips}.npz"),
        record=results_path("fewshot/{style}/models/added_{clips}.json"),
    params:
        steps=FEWSHOT["steps"],
        seed=FEWSHOT["seed"],
        lr=FEWSHOT_LR,
    threads: 1
    log:
        results_path("fewshot/{style}/logs/add_style_{clips}.log"),
    benchmark:
        results_path("fewshot/{style}/benchmarks/add_style_{clips}.tsv")
    script:
        "../scripts/add_style_fewshot.py"


use rule add_style_fewshot as add_style_fewshot_draw with:
    output:
        model=results_path("fewshot/{style}/models/added_{clips}_d{draw}.npz"),
        record=results_path("fewshot/{style}/models/added_{clips}_d{draw}.json"),
    params:
        steps=FEWSHOT["steps"],
        seed=lambda wildcards: FEWSHOT["seed"] + int(wildcards.draw),
        lr=FEWSHOT_LR,
    log:
        results_path("fewshot/{style}/logs/add_style_{clips}_d{draw}.log"),
    benchmark:
        results_path("fewshot/{style}/benchmarks/add_style_{clips}_d{draw}.tsv")


rule evaluate_fewshot:
    """The test split in the left-out style: trained-in model, added-style models, identity and offset."""
    input:
        shards=data_path("shards"),
        stores=expand(data_path("clips/batch_{batch}.h5"), batch=BATCHES),
        refine=results_path("models/refine.pt"),
        trained_in=results_path("models/gan_full.npz"),
        judges=results_path("judges"),
        added=expand(results_path("fewshot/{{style}}/models/{name}.npz"), name=FEWSHOT_ADDED),
    output:
        directory(results_path("fewshot/{style}/eval")),
    params:
        names=FEWSHOT_ADDED,
        cfg=lambda wildcards: fewshot_evaluate_cfg(wildcards.style),
        seed=config["seed"],
    threads: 1
    log:
        results_path("fewshot/{style}/logs/evaluate.log"),
    benchmark:
        results_path("fewshot/{style}/benchmarks/evaluate.tsv")
    script:
        "../scripts/evaluate_fewshot.py"


rule fewshot_summary:
    """The few-shot table: each left-out style added back from 1, 3, 10 clips against the trained-in model."""
    input:
        evals=expand(results_path("fewshot/{style}/eval"), style=FEWSHOT_STYLES),
        records=expand(results_path("fewshot/{style}/models/{name}.json"), style=FEWSHOT_STYLES, name=FEWSHOT_ADDED),
    output:
        summary=results_path("fewshot/summary.md"),
        table=results_path("fewshot/summary.csv"),
    params:
        styles=FEWSHOT_STYLES,
    log:
        results_path("logs/fewshot_summary.log"),
    script:
        "../scripts/fewshot_summary.py"
