#!/usr/bin/env bash
# A one-node Slurm on this machine, for tests/it/slurm/local.rs and for trying
# `jam run --executor slurm` by hand (docs/cluster.md).
#
#   .ci/slurm/local-cluster.sh start DIR   installs Debian's slurm-wlm and munge when sbatch is
#                                          missing (needs root and apt-get), writes
#                                          DIR/slurm.conf (state, spool, logs, pids under DIR),
#                                          starts munged (as the munge user, own socket and key),
#                                          slurmctld and slurmd, and waits until the node is idle
#   .ci/slurm/local-cluster.sh stop DIR    stops the three daemons by the pids in DIR/*.pid
#
# Clients need SLURM_CONF=DIR/slurm.conf (start prints it). The daemons use their own ports
# (16817, 16818) and munge socket, so a Slurm or munge already on the machine is not touched.
# Exit status of start: 0 running; 3 cannot install (not root, no apt-get, install failed);
# 4 a daemon did not start (the last lines of its log are printed).
set -euo pipefail

cmd=${1:-}
dir=${2:-}
if [[ -z "$cmd" || -z "$dir" ]]; then
    echo "usage: $0 start|stop DIR" >&2
    exit 2
fi

stop() { # SIGTERM to the three daemons at once, then up to 5 s each before SIGKILL
    local name pid i
    local -a names=() pids=()
    for name in slurmd slurmctld munged; do
        [[ -f "$dir/$name.pid" ]] || continue
        pid=$(cat "$dir/$name.pid" 2>/dev/null || true)
        [[ "$pid" =~ ^[0-9]+$ ]] || continue
        kill "$pid" 2>/dev/null || continue
        names+=("$name")
        pids+=("$pid")
    done
    for i in "${!pids[@]}"; do
        pid=${pids[$i]}
        for _ in $(seq 1 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        kill -9 "$pid" 2>/dev/null || true
        echo "stopped ${names[$i]} (pid $pid)"
    done
}

if [[ "$cmd" == stop ]]; then
    stop
    exit 0
fi
if [[ "$cmd" != start ]]; then
    echo "usage: $0 start|stop DIR" >&2
    exit 2
fi

mkdir -p "$dir"

# 1. The packages.
if ! command -v sbatch >/dev/null || ! command -v slurmctld >/dev/null ||
    ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    if [[ $(id -u) -ne 0 ]]; then
        echo "slurm-wlm or munge is not installed and this is not root: cannot install" >&2
        exit 3
    fi
    if ! command -v apt-get >/dev/null; then
        echo "slurm-wlm or munge is not installed and there is no apt-get" >&2
        exit 3
    fi
    echo "installing slurm-wlm and munge (apt-get)" >&2
    export DEBIAN_FRONTEND=noninteractive
    if ! apt-get install -y -q slurm-wlm munge >"$dir/apt.log" 2>&1; then
        if ! { apt-get update -q && apt-get install -y -q slurm-wlm munge; } >>"$dir/apt.log" 2>&1; then
            echo "apt-get install slurm-wlm munge failed:" >&2
            tail -n 5 "$dir/apt.log" >&2
            exit 3
        fi
    fi
fi
if [[ $(id -u) -ne 0 ]]; then
    echo "starting slurmctld and slurmd as SlurmUser=root needs root" >&2
    exit 3
fi
if ! id munge >/dev/null 2>&1; then
    echo "no munge user (the munge package creates it)" >&2
    exit 3
fi

# 2. The folders and the configuration. munged (as the munge user) must reach its folder.
mkdir -p "$dir"/{state,spool,munge}
chmod 755 "$dir"
chown munge:munge "$dir/munge"
chmod 700 "$dir/munge"
host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ { print int($2 / 1024) }' /proc/meminfo)
# Never announce more memory than the node has: slurmd would drain it.
real_mb=$((mem_mb < 20000 ? mem_mb * 9 / 10 : 20000))
cat >"$dir/slurm.conf" <<EOF
# A one-node Slurm for jam's tests (.ci/slurm/local-cluster.sh).
ClusterName=jamtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
MinJobAge=600
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$real_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$dir/slurm.conf"

fail() {
    echo "$1 did not start; last lines of its log:" >&2
    tail -n 8 "$2" >&2 2>/dev/null || true
    stop >&2
    exit 4
}

wait_pid() { # name pidfile: waits up to 10 s for the daemon's pid file and process
    local i pid
    for i in $(seq 1 100); do
        pid=$(cat "$2" 2>/dev/null || true)
        if [[ "$pid" =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null; then
            return 0
        fi
        sleep 0.1
    done
    return 1
}

# 3. munged: its own key, socket, pid, log and seed, as the munge user.
key="$dir/munge/munge.key"
dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
chown munge:munge "$key"
chmod 400 "$key"
runuser -u munge -- /usr/sbin/munged --force \
    --socket="$dir/munge/munge.socket" --key-file="$key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
    --seed-file="$dir/munge/munged.seed" </dev/null >"$dir/munged.out" 2>&1 ||
    fail munged "$dir/munged.out"
wait_pid munged "$dir/munge/munged.pid" || fail munged "$dir/munge/munged.log"
cp "$dir/munge/munged.pid" "$dir/munged.pid"

# 4. slurmctld, then slurmd (both daemonise and write their pid files).
slurmctld -c -f "$SLURM_CONF" </dev/null >"$dir/slurmctld.out" 2>&1 || fail slurmctld "$dir/slurmctld.log"
wait_pid slurmctld "$dir/slurmctld.pid" || fail slurmctld "$dir/slurmctld.log"
slurmd -f "$SLURM_CONF" -N "$host" </dev/null >"$dir/slurmd.out" 2>&1 || fail slurmd "$dir/slurmd.log"
wait_pid slurmd "$dir/slurmd.pid" || fail slurmd "$dir/slurmd.log"

# 5. The node idle (at most 30 s).
for i in $(seq 1 60); do
    state=$(sinfo -h -N -n "$host" -o %T 2>/dev/null || true)
    if [[ "$state" == idle* ]]; then
        echo "SLURM_CONF=$SLURM_CONF"
        echo "node $host idle: $cpus CPUs, partition debug" >&2
        exit 0
    fi
    sleep 0.5
done
echo "node $host not idle after 30 s (state: ${state:-none})" >&2
tail -n 8 "$dir/slurmctld.log" "$dir/slurmd.log" >&2 || true
stop >&2
exit 4
