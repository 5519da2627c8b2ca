# Training stages: refine-net pretraining, then one GAN per variant (full and the ablations). The same rules run
# once more per training seed for the headline table (results/seeds/{seed}/models/; the data split keeps `seed`).


rule pretrain_refine:
    """Pretrain the convolutional refine net on real windows of every style (Adam)."""
    input:
        shards=data_path("shards"),
    output:
        model=results_path("models/refine.pt"),
        log_csv=results_path("models/refine.log.csv"),
        curve=results_path("models/refine_curve.png"),
    params:
        cfg=REFINE_CFG,
        seed=config["seed"],
    threads: 2
    resources:
        **gpu_resources("refine_mem_mb"),
    log:
        results_path("logs/pretrain_refine.log"),
    benchmark:
        results_path("benchmarks/pretrain_refine.tsv")
    script:
        "../scripts/pretrain_refine.py"


rule train_gan:
    """Train the residual-LSTM generator and the discriminator for one variant (RMSprop); publish the snapshot the
    judges rate best on the val and train walks, worst style first (gan.select_every)."""
    input:
        shards=data_path("shards"),
        refine=results_path("models/refine.pt"),
        **GAN_SELECT_INPUTS,
    output:
        model=results_path("models/gan_{variant}.npz"),
        log_csv=results_path("models/gan_{variant}.log.csv"),
        curve=results_path("models/gan_{variant}_curve.png"),
    params:
        cfg=GAN_CFG,
        seed=config["seed"],
    threads: 1
    resources:
        **gpu_resources("gan_mem_mb"),
    log:
        results_path("logs/train_gan_{variant}.log"),
    benchmark:
        results_path("benchmarks/train_gan_{variant}.tsv")
    script:
        "../scripts/train_gan.py"


use rule pretrain_refine as pretrain_refine_seed with:
    output:
        model=results_path("seeds/{seed}/models/refine.pt"),
        log_csv=results_path("seeds/{seed}/models/refine.log.csv"),
        curve=results_path("seeds/{seed}/models/refine_curve.png"),
    params:
        cfg=REFINE_CFG,
        seed=lambda wildcards: int(wildcards.seed),
    log:
        results_path("seeds/{seed}/logs/pretrain_refine.log"),
    benchmark:
        results_path("seeds/{seed}/benchmarks/pretrain_refine.tsv")


use rule train_gan as train_gan_seed with:
    input:
        shards=data_path("shards"),
        refine=results_path("seeds/{seed}/models/refine.pt"),
        **GAN_SELECT_INPUTS,
    output:
        model=results_path("seeds/{seed}/models/gan_{variant}.npz"),
        log_csv=results_path("seeds/{seed}/models/gan_{variant}.log.csv"),
        curve=results_path("seeds/{seed}/models/gan_{variant}_curve.png"),
    params:
        cfg=GAN_CFG,
        seed=lambda wildcards: int(wildcards.seed),
    log:
        results_path("seeds/{seed}/logs/train_gan_{variant}.log"),
    benchmark:
        results_path("seeds/{seed}/benchmarks/train_gan_{variant}.tsv")


rule release_model:
    """The model that ships (``make bundle-model`` copies it into the package): the selected default model with a
    record of its training data, their licence, the commit and the training config."""
    input:
        model=results_path("models/gan_full.npz"),
        shards=data_path("shards"),
    output:
        results_path("release/model.npz"),
    params:
        licence=config["release"]["licence"],
        cfg={"train": GAN_CFG, "data": {k: config.get(k) for k in ("source", "styles", "windows", "split", "seed")}},
    log:
        results_path("logs/release_model.log"),
    script:
        "../scripts/release_model.py"
