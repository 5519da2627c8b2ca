#!/usr/bin/env bash
# A single-node SLURM on this host, for `make test-slurm` (root, no systemd, no accounting database).
#
#   tools/slurm/cluster.sh status   exit 0 when a SLURM controller answers (and a node is up)
#   tools/slurm/cluster.sh start    when none answers: install the Debian packages if missing
#                                   (slurmctld slurmd slurm-client munge), write a slurm.conf for this
#                                   host, start munged (unless it runs), slurmctld and slurmd
#   tools/slurm/cluster.sh stop     stop only what `start` started (recorded in $STATE/started),
#                                   remove the slurm.conf it wrote and its state folder
#   tools/slurm/cluster.sh env      print `export SLURM_CONF=...` when `start` used a private config
#
# The state (spool folders, logs, pid files) lives in $RESLGAN_SLURM_STATE
# (default /var/spool/reslgan-slurm). /etc/slurm/slurm.conf is written only when no file is there;
# if another one exists (a cluster that does not answer), ours goes to $STATE/slurm.conf and the
# clients find it through SLURM_CONF (see `env`). Packages installed here stay installed.
set -euo pipefail

STATE=${RESLGAN_SLURM_STATE:-/var/spool/reslgan-slurm}
MARKER="# written by reslgan tools/slurm/cluster.sh"
SYSCONF=/etc/slurm/slurm.conf

say() { echo "[slurm] $*" >&2; }
die() { say "error: $*"; exit 1; }

load_env() {
    if [[ -f $STATE/env ]]; then
        # shellcheck disable=SC1091
        source "$STATE/env"
    fi
}

answers() {
    # A controller answers and at least one node is usable (idle, mixed or allocated).
    command -v sinfo >/dev/null 2>&1 || return 1
    local states
    states=$(timeout 10 sinfo -h -o '%T' 2>/dev/null) || return 1
    grep -qE '^(idle|mixed|allocated|completing)' <<<"$states"
}

wait_for() {  # wait_for SECONDS WHAT COMMAND...
    local limit=$1 what=$2
    shift 2
    local t=0
    until "$@"; do
        ((t >= limit)) && return 1
        sleep 1
        t=$((t + 1))
    done
    say "$what after ${t}s"
}

record() { echo "$1 $2" >>"$STATE/started"; }

pid_from() {  # the pid in FILE, waiting a little for a daemon to write it
    local file=$1 t=0
    while [[ ! -s $file ]] && ((t < 20)); do sleep 0.5; t=$((t + 1)); done
    [[ -s $file ]] || die "no pid file $file"
    tr -d ' \n' <"$file"
}

install_packages() {
    local missing=()
    for exe in slurmctld slurmd sbatch munged; do
        command -v "$exe" >/dev/null 2>&1 || [[ -x /usr/sbin/$exe ]] || missing+=("$exe")
    done
    ((${#missing[@]} == 0)) && return 0
    say "missing ${missing[*]}: apt-get install slurmctld slurmd slurm-client munge"
    command -v apt-get >/dev/null || die "no apt-get: install SLURM (slurmctld, slurmd, client) and munge yourself"
    local policy=/usr/sbin/policy-rc.d made_policy=0
    if [[ ! -e $policy ]]; then  # keep the packages' init scripts from starting daemons during the install
        printf '#!/bin/sh\nexit 101\n' >"$policy"
        chmod +x "$policy"
        made_policy=1
    fi
    local rc=0
    { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurmctld slurmd slurm-client munge; } \
        >"$STATE/apt.log" 2>&1 || rc=$?
    ((made_policy)) && rm -f "$policy"
    ((rc == 0)) || { tail -20 "$STATE/apt.log" >&2; die "apt-get failed (log: $STATE/apt.log)"; }
    say "installed: $(dpkg-query -W -f='${Package} ${Version}, ' slurmctld slurmd slurm-client munge)"
}

start_munge() {
    if timeout 10 munge -n 2>/dev/null | timeout 10 unmunge >/dev/null 2>&1; then
        say "munged already runs"
        return 0
    fi
    local key=/etc/munge/munge.key
    if [[ ! -s $key ]]; then
        mkdir -p /etc/munge
        if [[ -x /usr/sbin/mungekey ]]; then
            /usr/sbin/mungekey --create --keyfile="$key"
        else
            dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
        fi
        say "created $key"
    fi
    chown munge:munge "$key" && chmod 400 "$key"
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown munge:munge /run/munge /var/lib/munge /var/log/munge
    chmod 755 /run/munge
    rm -f /run/munge/munged.pid
    su -s /bin/sh munge -c /usr/sbin/munged
    record munged "$(pid_from /run/munge/munged.pid)"
    wait_for 20 "munged answers" sh -c 'munge -n | unmunge >/dev/null 2>&1' || die "munged does not answer"
}

write_conf() {
    local conf=$1 host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(awk '/^MemTotal:/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)
    mkdir -p "$(dirname "$conf")"
    cat >"$conf" <<EOF
$MARKER (remove with: tools/slurm/cluster.sh stop)
ClusterName=reslgan
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
# pgid, not linuxproc: linuxproc finds a job's processes through their parents, so one reparented to init (a
# scancelled job's Snakemake that hangs in its shutdown after its batch shell died) escapes the final SIGKILL
ProctrackType=proctrack/pgid
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
# keep finished jobs visible to squeue/scontrol for an hour (no accounting database: squeue reports states)
MinJobAge=3600
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    say "wrote $conf (node $host, $cpus CPUs, ${mem} MB)"
}

cmd_start() {
    [[ $(id -u) == 0 ]] || die "needs root (apt-get, munged, slurmd)"
    load_env
    if answers; then
        say "SLURM already answers; nothing started"
        return 0
    fi
    if [[ -s $STATE/started ]]; then
        say "stale state from an earlier start in $STATE: stopping it first"
        cmd_stop
    fi
    mkdir -p "$STATE"/{ctld,d,log}
    : >"$STATE/started"
    install_packages
    start_munge
    local conf=$SYSCONF
    if [[ -e $SYSCONF ]] && ! grep -qF "$MARKER" "$SYSCONF"; then
        conf=$STATE/slurm.conf
        say "$SYSCONF is someone else's: using $conf through SLURM_CONF"
        echo "export SLURM_CONF=$conf" >"$STATE/env"
        export SLURM_CONF=$conf
    fi
    write_conf "$conf"
    echo "conf $conf" >>"$STATE/started"
    rm -f "$STATE/slurmctld.pid" "$STATE/slurmd.pid"
    /usr/sbin/slurmctld -f "$conf"
    record slurmctld "$(pid_from "$STATE/slurmctld.pid")"
    wait_for 30 "slurmctld answers" sh -c 'timeout 5 scontrol ping 2>/dev/null | grep -q UP' \
        || { tail -20 "$STATE/log/slurmctld.log" >&2; die "slurmctld does not answer"; }
    /usr/sbin/slurmd -f "$conf"
    record slurmd "$(pid_from "$STATE/slurmd.pid")"
    wait_for 60 "node up" answers || { tail -20 "$STATE/log/slurmd.log" >&2; die "the node does not come up"; }
    sinfo >&2
}

stop_pid() {  # stop_pid NAME PID: TERM, then KILL after 20 s; only if PID still is that program
    local name=$1 pid=$2 t=0
    [[ -r /proc/$pid/comm ]] || return 0
    [[ $(cat "/proc/$pid/comm") == "$name" ]] || { say "pid $pid is no longer $name: left alone"; return 0; }
    kill -TERM "$pid" 2>/dev/null || return 0
    while kill -0 "$pid" 2>/dev/null; do
        if ((t >= 40)); then kill -KILL "$pid" 2>/dev/null || true; break; fi
        sleep 0.5
        t=$((t + 1))
    done
    say "stopped $name ($pid)"
}

cmd_stop() {
    load_env
    if [[ ! -s $STATE/started ]]; then
        say "nothing recorded in $STATE/started: nothing to stop"
        return 0
    fi
    local slurmd_pid="" ctld_pid="" munged_pid="" conf=""
    while read -r name value; do
        case $name in
            slurmd) slurmd_pid=$value ;;
            slurmctld) ctld_pid=$value ;;
            munged) munged_pid=$value ;;
            conf) conf=$value ;;
        esac
    done <"$STATE/started"
    # Every job on a controller we started is ours (a test's): cancel what is left before stopping.
    if [[ -n $ctld_pid ]] && answers; then
        local left
        left=$(squeue -h -t PENDING,RUNNING,CONFIGURING,COMPLETING -o '%A' 2>/dev/null || true)
        if [[ -n $left ]]; then
            say "cancelling jobs left on our controller: $(echo $left)"
            # shellcheck disable=SC2086
            scancel $left || true
            sleep 3
        fi
    fi
    [[ -n $slurmd_pid ]] && stop_pid slurmd "$slurmd_pid"
    [[ -n $ctld_pid ]] && stop_pid slurmctld "$ctld_pid"
    [[ -n $munged_pid ]] && stop_pid munged "$munged_pid"
    if [[ -n $conf && -f $conf ]] && grep -qF "$MARKER" "$conf"; then
        rm -f "$conf"
        say "removed $conf"
    fi
    rm -rf "$STATE"
}

case ${1:-} in
    status) load_env; answers ;;
    start) cmd_start ;;
    stop) cmd_stop ;;
    env) [[ -f $STATE/env ]] && cat "$STATE/env" || true ;;
    *) echo "usage: $0 status|start|stop|env" >&2; exit 2 ;;
esac
