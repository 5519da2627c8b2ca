# Data stages: a catalogue of labelled BVH files (from one source kind), clips in batches, shards.

if config["source"] == "cmu":

    rule download:
        """Download the configured CMU trials (checksummed, retrying, locked) and write the catalogue."""
        output:
            catalog=data_path("catalog.tsv"),
            rejects=data_path("catalog_rejects.tsv"),
            lock=data_path("raw/cmu/download.lock"),
        params:
            cfg=config["download"],
            raw_dir=lambda wildcards, output: os.path.dirname(output.lock),
            on_bad_input=config["on_bad_input"],
            styles=config["styles"],
        log:
            data_path("logs/download.log"),
        benchmark:
            data_path("benchmarks/download.tsv")
        script:
            "../scripts/download.py"

elif config["source"] == "public":

    rule download_public:
        """Fetch the pinned files of public repositories (checksummed, retrying) and write their catalogue."""
        output:
            catalog=data_path("catalog.tsv"),
            rejects=data_path("catalog_rejects.tsv"),
        params:
            cfg=config["download"],
            raw_dir=data_path("raw/public"),
            styles=config["styles"],
        log:
            data_path("logs/download_public.log"),
        benchmark:
            data_path("benchmarks/download_public.tsv")
        script:
            "../scripts/download_public.py"

elif config["source"] == "bvh_dir":

    rule catalog:
        """Catalogue a local folder of BVH files from its labels table."""
        input:
            labels=config["bvh_dir"]["labels"],
        output:
            catalog=data_path("catalog.tsv"),
            rejects=data_path("catalog_rejects.tsv"),
        params:
            cfg=config["bvh_dir"],
            styles=config["styles"],
        log:
            data_path("logs/catalog.log"),
        benchmark:
            data_path("benchmarks/catalog.tsv")
        script:
            "../scripts/catalog.py"

else:

    rule synthesize:
        """Write procedural CMU-skeleton BVH clips (neutral, tired, zombie, ...) and their catalogue."""
        output:
            catalog=data_path("catalog.tsv"),
            rejects=data_path("catalog_rejects.tsv"),
            labels=data_path("raw/synthetic/labels.tsv"),
        params:
            cfg=config["synthetic"],
            raw_dir=lambda wildcards, output: os.path.dirname(output.labels),
            seed=config["seed"],
            styles=config["styles"],
        log:
            data_path("logs/synthesize.log"),
        benchmark:
            data_path("benchmarks/synthesize.tsv")
        script:
            "../scripts/synthesize.py"


rule prepare:
    """Parse, clean, retarget and encode one batch of the catalogue into a clip-store file."""
    input:
        catalog=data_path("catalog.tsv"),
    output:
        store=data_path("clips/batch_{batch}.h5"),
        rejects=data_path("clips/rejects_{batch}.tsv"),
    params:
        n_batches=N_BATCHES,
        fps=config["fps"],
        on_bad_input=config["on_bad_input"],
    log:
        data_path("logs/prepare_{batch}.log"),
    benchmark:
        data_path("benchmarks/prepare_{batch}.tsv")
    script:
        "../scripts/prepare.py"


rule shards:
    """Cut clips into windows: HDF5 shards, Parquet index, train-split statistics; merge the rejects."""
    input:
        stores=expand(data_path("clips/batch_{batch}.h5"), batch=BATCHES),
        rejects=[data_path("catalog_rejects.tsv")] + expand(data_path("clips/rejects_{batch}.tsv"), batch=BATCHES),
    output:
        shards=directory(data_path("shards")),
        rejects=data_path("rejects.tsv"),
    params:
        windows=config["windows"],
        split=config["split"],
        seed=config["seed"],
    log:
        data_path("logs/shards.log"),
    benchmark:
        data_path("benchmarks/shards.tsv")
    script:
        "../scripts/shards.py"
