#!/usr/bin/env bash
# A real single-node SLURM cluster on this machine, for tests/test_slurm.py:
#   bash .ci/slurm-cluster.sh start   # install (Debian packages), configure, start, wait for an idle node
#   bash .ci/slurm-cluster.sh stop    # stop every daemon it started, by PID
# munged, mariadbd, slurmdbd, slurmctld and slurmd run as root (munged as munge) with their
# state, logs and PIDs in $TDBN_SLURM_STATE; everything listens on 127.0.0.1 only. The
# config is written to /etc/slurm/slurm.conf because the executor plugin's job step strips
# SLURM_CONF from the inner srun's environment.
set -euo pipefail

STATE="${TDBN_SLURM_STATE:-/tmp/tdbn-slurm}"
CLUSTER=tdbn
NODE="$(hostname -s)"
# stopped in this order, the reverse of the start order: node, controller, accounting, database, munge
DAEMONS="slurmd slurmctld slurmdbd mariadbd munged"
DB_PASSWORD=tdbn-ci   # a throwaway database on 127.0.0.1 that lives as long as the cluster

log() { echo "slurm-cluster: $*"; }

install_packages() {
    local missing=()
    for command in slurmctld slurmd slurmdbd munged mariadbd sacct; do
        command -v "$command" >/dev/null || missing+=("$command")
    done
    [ ${#missing[@]} -eq 0 ] && return
    log "installing slurm-wlm munge slurmdbd mariadb-server (missing: ${missing[*]})"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge slurmdbd mariadb-server >/dev/null
}

# Run "$@" in the background with its output in $STATE/log/<name>.out; record its PID.
spawn() {
    local name="$1"; shift
    "$@" >"$STATE/log/$name.out" 2>&1 &
    echo $! >"$STATE/pid/$name"
}

# Wait up to $1 seconds for the command after it to succeed.
wait_for() {
    local seconds="$1"; shift
    local deadline=$((SECONDS + seconds))
    until "$@" >/dev/null 2>&1; do
        if [ $SECONDS -ge $deadline ]; then
            log "timed out after ${seconds}s waiting for: $*"
            tail -n 20 "$STATE"/log/* >&2 || true
            return 1
        fi
        sleep 0.5
    done
}

# The PID recorded for daemon $1, if that process still runs and is that daemon.
running_pid() {
    local pid
    [ -f "$STATE/pid/$1" ] || return 1
    pid="$(cat "$STATE/pid/$1")"
    tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null | grep -q "/$1 " || return 1
    echo "$pid"
}

node_idle() { sinfo -h -N -n "$NODE" -o %T | grep -qx idle; }

write_slurm_conf() {
    local node_line
    node_line="$(slurmd -C | head -n 1)"   # NodeName=... CPUs=... RealMemory=...
    mkdir -p /etc/slurm
    cat >/etc/slurm/slurm.conf <<EOF
# Written by tdbn's .ci/slurm-cluster.sh: one node on 127.0.0.1, state in $STATE.
ClusterName=$CLUSTER
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/linux
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=6819
MinJobAge=300
ReturnToService=2
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$STATE/slurmctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=$STATE/run/slurmctld.pid
SlurmdPidFile=$STATE/run/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=main Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    cat >/etc/slurm/slurmdbd.conf <<EOF
# Written by tdbn's .ci/slurm-cluster.sh.
AuthType=auth/munge
DbdHost=localhost
DbdAddr=127.0.0.1
DbdPort=6819
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=3306
StorageUser=slurm
StoragePass=$DB_PASSWORD
StorageLoc=slurm_acct_db
PidFile=$STATE/run/slurmdbd.pid
LogFile=$STATE/log/slurmdbd.log
EOF
    chmod 600 /etc/slurm/slurmdbd.conf
}

start_munge() {
    [ -s /etc/munge/munge.key ] || { mungekey --create --keyfile /etc/munge/munge.key; }
    chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown munge:munge /run/munge /var/lib/munge /var/log/munge
    spawn munged setpriv --reuid=munge --regid=munge --init-groups /usr/sbin/munged --foreground
    wait_for 20 munge -n
}

start_mariadb() {
    local datadir="$STATE/mysql"
    mkdir -p "$datadir"
    mariadb-install-db --user=root --datadir="$datadir" --auth-root-authentication-method=socket >"$STATE/log/mariadb-install.out" 2>&1
    spawn mariadbd /usr/sbin/mariadbd --user=root --datadir="$datadir" --bind-address=127.0.0.1 --port=3306 \
        --socket="$STATE/run/mysqld.sock" --pid-file="$STATE/run/mariadbd.pid"
    wait_for 60 mariadb --socket="$STATE/run/mysqld.sock" -e "select 1"
    mariadb --socket="$STATE/run/mysqld.sock" <<EOF
CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$DB_PASSWORD';
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASSWORD';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
EOF
}

start() {
    local name pid
    for name in $DAEMONS; do
        if pid="$(running_pid "$name")"; then
            log "$name of an earlier start still runs (PID $pid): run '$0 stop' first"
            return 1
        fi
    done
    install_packages
    rm -rf "$STATE"
    mkdir -p "$STATE"/{log,pid,run,slurmctld,slurmd}
    write_slurm_conf
    start_munge
    start_mariadb
    spawn slurmdbd /usr/sbin/slurmdbd -D
    wait_for 60 sacctmgr -n list cluster
    sacctmgr -i add cluster "$CLUSTER" >/dev/null || true
    spawn slurmctld /usr/sbin/slurmctld -D -i
    wait_for 60 scontrol ping
    spawn slurmd /usr/sbin/slurmd -D
    wait_for 120 node_idle
    log "node $NODE idle in partition main (state in $STATE); stop with: $0 stop"
}

stop() {
    local name pid
    for name in $DAEMONS; do
        if pid="$(running_pid "$name")"; then
            kill -TERM "$pid" 2>/dev/null || true
            for _ in $(seq 1 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
            kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
        fi
        rm -f "$STATE/pid/$name"
    done
    log "stopped"
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
