# Evaluation: stylize the test split with every method, metrics, figures, samples and the report; the same per
# training seed, and the headline table over seeds (mean and 95 % interval).

# What the report shows of the workflow config: only the sections that shape the evaluated models and data, so an
# edit elsewhere (download, resources, ...) does not rerun the evaluation.
SHOWN_CONFIG = {k: config.get(k) for k in ("seed", "fps", "source", "styles", "windows", "split", "train", "evaluate")}

# What the judges depend on: the evaluate keys that shape them (classifier_*, judge_seeds) and the frame rate.
JUDGE_CONFIG = {k: v for k, v in config["evaluate"].items() if k.startswith("classifier_") or k == "judge_seeds"}


rule judges:
    """The style, pose-only style and action judges, trained once on the shards' real windows: every evaluation
    (each training seed, the few-shot target) is graded by the same judges."""
    input:
        shards=data_path("shards"),
    output:
        directory(results_path("judges")),
    params:
        cfg=JUDGE_CONFIG,
        fps=config["fps"],
    threads: 1
    log:
        results_path("logs/judges.log"),
    benchmark:
        results_path("benchmarks/judges.tsv")
    script:
        "../scripts/train_judges.py"


rule evaluate:
    """Compare reslgan, its ablations, identity and the Gram baseline on the same test clips."""
    input:
        shards=data_path("shards"),
        stores=expand(data_path("clips/batch_{batch}.h5"), batch=BATCHES),
        refine=results_path("models/refine.pt"),
        models=expand(results_path("models/gan_{variant}.npz"), variant=VARIANTS),
        rejects=data_path("rejects.tsv"),
        judges=results_path("judges"),
    output:
        report(
            directory(results_path("eval")),
            patterns=["figures/{name}.png", "report.html"],
            caption="../report/evaluate.rst",
            category="Evaluation",
        ),
    params:
        variants=VARIANTS,
        cfg=config["evaluate"],
        config=SHOWN_CONFIG,
        seed=config["seed"],
    threads: 1
    log:
        results_path("logs/evaluate.log"),
    benchmark:
        results_path("benchmarks/evaluate.tsv")
    script:
        "../scripts/evaluate.py"


use rule evaluate as evaluate_seed with:
    input:
        shards=data_path("shards"),
        stores=expand(data_path("clips/batch_{batch}.h5"), batch=BATCHES),
        refine=results_path("seeds/{seed}/models/refine.pt"),
        models=expand(results_path("seeds/{{seed}}/models/gan_{variant}.npz"), variant=VARIANTS),
        rejects=data_path("rejects.tsv"),
        judges=results_path("judges"),
    output:
        directory(results_path("seeds/{seed}/eval")),
    params:
        variants=VARIANTS,
        cfg=config["evaluate"],
        config=SHOWN_CONFIG,
        seed=lambda wildcards: int(wildcards.seed),
    log:
        results_path("seeds/{seed}/logs/evaluate.log"),
    benchmark:
        results_path("seeds/{seed}/benchmarks/evaluate.tsv")


rule seeds_summary:
    """The headline numbers over the training seeds: mean and 95 % t-interval per method and action group."""
    input:
        evals=expand(results_path("seeds/{seed}/eval"), seed=SEEDS),
    output:
        summary=results_path("seeds/summary.md"),
        table=results_path("seeds/headline_seeds.csv"),
    params:
        seeds=SEEDS,
    log:
        results_path("logs/seeds_summary.log"),
    benchmark:
        results_path("benchmarks/seeds_summary.tsv")
    script:
        "../scripts/seeds_summary.py"
