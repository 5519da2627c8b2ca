# Evaluation: stylize the test split with every method, metrics, figures, samples and the report.


rule evaluate:
    """Compare reslgan, its ablations, identity and the Gram baseline on the same test clips."""
    input:
        shards=data_path("shards"),
        stores=expand(data_path("clips/batch_{batch}.h5"), batch=BATCHES),
        refine=results_path("models/refine.pt"),
        models=expand(results_path("models/gan_{variant}.pt"), variant=VARIANTS),
        rejects=data_path("rejects.tsv"),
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
        config=config,
        seed=config["seed"],
    threads: 2
    log:
        results_path("logs/evaluate.log"),
    benchmark:
        results_path("benchmarks/evaluate.tsv")
    script:
        "../scripts/evaluate.py"
