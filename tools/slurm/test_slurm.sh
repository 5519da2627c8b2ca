#!/usr/bin/env bash
# make test-slurm: the CI workflow through workflow/profiles/slurm on a real SLURM, checked against a local run.
#
#  1. SLURM: use the one that answers (and leave it running), else start a single-node one on this host
#     (tools/slurm/cluster.sh start: apt-get install, munge key, slurm.conf, munged/slurmctld/slurmd; root)
#     and stop exactly that at the end, whatever happens.
#  2. Copies of this checkout in a scratch folder ($RESLGAN_SLURM_WORK, default a new /tmp/reslgan-slurm.*):
#     local/ runs `snakemake results/eval --configfile config/ci.yaml --config gpu=0` on this host,
#     slurm/ runs the same target through the profile; every Snakemake job must have gone through sbatch
#     (its SLURM id, COMPLETED, its log) and metrics.parquet must equal the local one (ms, fps aside).
#  3. Scheduler kill: slurm/ trains gan_full again with a longer GAN (RESLGAN_SLURM_GAN_STEPS, default 300,
#     a checkpoint every 20 steps); once a checkpoint exists the job is scancelled; the profile's
#     `retries: 1` resubmits it, the rerun must log "resuming at step N", and its weights (model file and
#     final checkpoint) must equal an uninterrupted local run's.
#  4. No process of any of these SLURM jobs is left on this host (the scancelled job's included).
#
# Environment: BIN (the venv's bin, default .venv/bin), RESLGAN_SLURM_ARGS (replaces the plugin options
# for this cluster, default: --slurm-no-account --slurm-status-command squeue
# --slurm-init-seconds-before-status-checks 5), RESLGAN_SLURM_KEEP=1 keeps the scratch folder.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
HERE=$ROOT/tools/slurm
BIN=$(cd "${BIN:-$ROOT/.venv/bin}" && pwd)
WORK=${RESLGAN_SLURM_WORK:-$(mktemp -d /tmp/reslgan-slurm.XXXXXX)}
GAN_STEPS=${RESLGAN_SLURM_GAN_STEPS:-300}
read -r -a CLUSTER_ARGS <<<"${RESLGAN_SLURM_ARGS:---slurm-no-account --slurm-status-command squeue --slurm-init-seconds-before-status-checks 5}"
SLURM_OPTS=(--workflow-profile workflow/profiles/slurm "${CLUSTER_ARGS[@]}" --slurm-keep-successful-logs)
CI=(--configfile config/ci.yaml --config gpu=0)
LONG=(--configfile config/ci.yaml --config gpu=0
      "train={preset: ci, gan: {epochs: 1000, max_steps: $GAN_STEPS, checkpoint_every: 20}}")
CHECK=("$BIN/python" "$HERE/check_run.py")
export PATH="$BIN:$PATH"

T0=$SECONDS
say() { printf '[test-slurm %4ds] %s\n' $((SECONDS - T0)) "$*" >&2; }

started=0
bg_pids=()
ok=0
cleanup() {
    local rc=$?
    trap - EXIT INT TERM
    for pid in "${bg_pids[@]}"; do
        if kill -0 "$pid" 2>/dev/null; then
            say "stopping snakemake ($pid; a SLURM run cancels its jobs)"
            kill -INT "$pid" 2>/dev/null || true
            wait "$pid" 2>/dev/null || true
        fi
    done
    if ((started)); then
        "$HERE/cluster.sh" stop || { rc=1; ok=0; }
    fi
    if ((ok)) && [[ ${RESLGAN_SLURM_KEEP:-0} != 1 && -z ${RESLGAN_SLURM_WORK:-} ]]; then
        rm -rf "$WORK"
    else
        say "scratch folder kept: $WORK"
    fi
    ((ok)) && say "PASSED in $((SECONDS - T0)) s" || say "FAILED (exit $rc)"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

copy_tree() {  # this checkout's files (tracked and untracked, not ignored), no data/results/.venv
    mkdir -p "$1"
    if git -C "$ROOT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
        git -C "$ROOT" ls-files -z -co --exclude-standard | tar -C "$ROOT" -c --null --ignore-failed-read -T - |
            tar -x -C "$1"
    else
        tar -C "$ROOT" -c --exclude=./.venv --exclude=./.snakemake --exclude=./data --exclude=./results \
            --exclude=./logs --exclude=./benchmarks . | tar -x -C "$1"
    fi
}

start() {  # start DIR LOG snakemake-args...: snakemake in DIR (that copy's own reslgan) in the background -> $BG
    local dir=$1 log=$2
    shift 2
    (cd "$dir" && PYTHONPATH="$dir${PYTHONPATH:+:$PYTHONPATH}" exec timeout -s INT 3600 "$BIN/snakemake" "$@") \
        >"$log" 2>&1 &
    BG=$!
    bg_pids+=("$BG")
}

finish() {  # finish PID LOG: wait for a started snakemake; its log's tail and a failure if it failed
    local rc=0
    wait "$1" || rc=$?
    ((rc == 0)) || { tail -40 "$2" >&2; say "snakemake failed (exit $rc): $2"; return 1; }
}

run_in() {  # run_in DIR LOG snakemake-args...: the same in the foreground
    start "$@"
    finish "$BG" "$2"
}

# 1. a SLURM that answers
if "$HERE/cluster.sh" status; then
    say "SLURM answers: using it (left running afterwards)"
else
    say "no SLURM answers: starting a single-node one (stopped afterwards)"
    started=1
    "$HERE/cluster.sh" start
fi
eval "$("$HERE/cluster.sh" env)"
sinfo >&2
"$BIN/python" -c 'import snakemake_executor_plugin_slurm' 2>/dev/null \
    || { say "snakemake-executor-plugin-slurm missing in $BIN: $BIN/pip install -e '.[slurm]'"; exit 1; }

say "scratch folder $WORK"
copy_tree "$WORK/local"
copy_tree "$WORK/slurm"

# 2. the CI target through SLURM, and beside it (same seed, CPU) on this host
run_in "$WORK/slurm" "$WORK/slurm_dry.log" -n results/eval "${CI[@]}"
say "local run (background): snakemake -j2 results/eval ${CI[*]}"
start "$WORK/local" "$WORK/local.log" -j2 results/eval "${CI[@]}"
local_pid=$BG
say "SLURM run: snakemake results/eval ${SLURM_OPTS[*]} ${CI[*]}"
run_in "$WORK/slurm" "$WORK/slurm.log" results/eval "${SLURM_OPTS[@]}" "${CI[@]}"
say "SLURM run done"
finish "$local_pid" "$WORK/local.log"
say "local run done"
"${CHECK[@]}" jobs --dry-run "$WORK/slurm_dry.log" --log "$WORK/slurm.log"
"${CHECK[@]}" metrics "$WORK/local/results/eval/metrics.parquet" "$WORK/slurm/results/eval/metrics.parquet"
"${CHECK[@]}" weights "$WORK/local/results/models/refine.pt" "$WORK/slurm/results/models/refine.pt"
for model in gan_full gan_no_recon gan_with_refine; do
    "${CHECK[@]}" weights "$WORK/local/results/models/$model.npz" "$WORK/slurm/results/models/$model.npz"
done

# 3. a training job killed by the scheduler: resubmitted, resumed, same weights
ckpt=results/models/gan_full.ckpt
rm -rf "${WORK:?}/slurm/$ckpt" "${WORK:?}/local/$ckpt"
run_in "$WORK/slurm" "$WORK/resume_dry.log" -n results/models/gan_full.npz "${LONG[@]}"
say "uninterrupted local run (background) of a $GAN_STEPS-step GAN"
start "$WORK/local" "$WORK/resume_local.log" -j2 results/models/gan_full.npz "${LONG[@]}"
local_pid=$BG
say "SLURM run of the same: scancel of train_gan once a checkpoint exists"
start "$WORK/slurm" "$WORK/resume.log" results/models/gan_full.npz "${SLURM_OPTS[@]}" "${LONG[@]}"
sm_pid=$BG
killed=""
while kill -0 "$sm_pid" 2>/dev/null; do
    if compgen -G "$WORK/slurm/$ckpt/step_*.pt" >/dev/null; then
        killed=$(grep -oP 'SLURM jobid \K\d+(?= \(log: [^)]*/rule_train_gan/)' "$WORK/resume.log" | head -1 || true)
        if [[ -n $killed ]]; then
            newest=$(basename "$(compgen -G "$WORK/slurm/$ckpt/step_*.pt" | sort | tail -1)")
            say "checkpoint $newest exists: scancel $killed"
            scancel "$killed"
            break
        fi
    fi
    sleep 0.5
done
[[ -n $killed ]] || { tail -40 "$WORK/resume.log" >&2; say "train_gan ended before a checkpoint could be caught"; exit 1; }
finish "$sm_pid" "$WORK/resume.log"
say "SLURM run with the kill done"
"${CHECK[@]}" jobs --dry-run "$WORK/resume_dry.log" --log "$WORK/resume.log" --killed train_gan
"${CHECK[@]}" resume --log "$WORK/resume.log" --rule train_gan --max-steps "$GAN_STEPS"
finish "$local_pid" "$WORK/resume_local.log"
say "local run done"
"${CHECK[@]}" weights "$WORK/local/results/models/gan_full.npz" "$WORK/slurm/results/models/gan_full.npz"
last=$(basename "$(compgen -G "$WORK/local/$ckpt/step_*.pt" | sort | tail -1)")
"${CHECK[@]}" weights "$WORK/local/$ckpt/$last" "$WORK/slurm/$ckpt/$last"

# 4. nothing of the jobs left running (a scancelled job's processes included)
"${CHECK[@]}" leftovers --log "$WORK/slurm.log" --log "$WORK/resume.log"
ok=1
