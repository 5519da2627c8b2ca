# Batch stylization of a library of clips by the workflow (and so on SLURM): config key `stylize`.


rule stylize_library:
    """Stylize every BVH file of config stylize.inputs (files or folders) into every configured style."""
    input:
        model=config["stylize"]["model"] or results_path(f"models/gan_{config['stylize']['variant']}.npz"),
        inputs=config["stylize"]["inputs"],
    output:
        directory(results_path("stylized")),
    params:
        cfg=config["stylize"],
        on_bad_input=config["on_bad_input"],
    threads: 2  # worker processes, one torch thread each
    log:
        results_path("logs/stylize_library.log"),
    benchmark:
        results_path("benchmarks/stylize_library.tsv")
    script:
        "../scripts/stylize.py"
