# Evaluation: stylize the test split with every method, metrics, figures, samples and the report.


rule evaluate:
    """Compare reslgan, its ablations, identity and the Gram baseline on the same test clips."""
    input:
        shards=DATA + "/shards",
        stores=expand(DATA + "/clips/batch_{batch}.h5", batch=BATCHES),
        refine=RESULTS + "/models/refine.pt",
        models=expand(RESULTS + "/models/gan_{variant}.pt", variant=VARIANTS),
        rejects=DATA + "/rejects.tsv",
    output:
        directory(RESULTS + "/eval"),
    params:
        variants=VARIANTS,
        cfg=config["evaluate"],
        config=config,
        seed=config["seed"],
    threads: 2
    log:
        "logs/evaluate.log",
    benchmark:
        "benchmarks/evaluate.tsv"
    script:
        "../scripts/evaluate.py"
