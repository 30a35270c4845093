#!/usr/bin/env bash
# Start a single-node Slurm on this machine for tests (issue 18): munged (as
# the munge user), slurmctld and slurmd, without systemd. Needs root and
# Debian's slurm-wlm and munge packages (SLURM_INSTALL=1 installs them with
# apt-get). Everything lives in $SLURM_TEST_DIR (default /tmp/spurgear-slurm):
# slurm.conf, state, logs and the pid files of exactly the daemons started
# here, which scripts/slurm-down.sh stops. Clients need SLURM_CONF (printed).
# Exit 0: the cluster is up; exit 77: Slurm cannot run here (reason printed).
set -euo pipefail
D="${SLURM_TEST_DIR:-/tmp/spurgear-slurm}"
skip() { echo "slurm-up: cannot start Slurm here: $*" >&2; exit 77; }
[ "$(id -u)" = 0 ] || skip "not root"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  [ "${SLURM_INSTALL:-0}" = 1 ] || skip "slurm-wlm/munge not installed (SLURM_INSTALL=1 installs them)"
  command -v apt-get >/dev/null || skip "no apt-get"
  export DEBIAN_FRONTEND=noninteractive
  timeout 300 apt-get install -y --no-install-recommends slurm-wlm munge >"${TMPDIR:-/tmp}/slurm-apt.log" 2>&1 \
    || { timeout 120 apt-get update >/dev/null 2>&1 && timeout 300 apt-get install -y --no-install-recommends slurm-wlm munge \
      >"${TMPDIR:-/tmp}/slurm-apt.log" 2>&1; } \
    || skip "apt-get install slurm-wlm munge failed (see ${TMPDIR:-/tmp}/slurm-apt.log)"
fi
mkdir -p "$D/state" "$D/spool" || skip "cannot create $D"
conf="$D/slurm.conf"
host="$(hostname -s 2>/dev/null || uname -n)"
node="$(slurmd -C 2>/dev/null | head -n1 || true)"
case "$node" in NodeName=*) ;; *) skip "slurmd -C printed no node line: $node" ;; esac
cat >"$conf" <<CONF
ClusterName=spurgear-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# a requeued job waits cred_expire seconds before it may start again (default 120)
AuthInfo=cred_expire=10
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/slurmctld.log
SlurmdLogFile=$D/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_interval=1
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
# munged: refuses root while its files belong to munge, so run it as munge
if ! alive "$D/munged.pid"; then
  if pgrep -x munged >/dev/null; then
    echo "slurm-up: using the munged already running (not ours to stop)" >&2
  else
    mkdir -p /run/munge && chown munge:munge /run/munge && chmod 0755 /run/munge
    [ -s /etc/munge/munge.key ] || { command -v mungekey >/dev/null && mungekey -c -f -k /etc/munge/munge.key \
      && chown munge:munge /etc/munge/munge.key; } || skip "no /etc/munge/munge.key"
    runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid || skip "munged did not start"
    for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$D/munged.pid" || skip "munged wrote no pid file"
  fi
fi
export SLURM_CONF="$conf"
alive "$D/slurmctld.pid" || slurmctld -f "$conf" || skip "slurmctld did not start (see $D/slurmctld.log)"
alive "$D/slurmd.pid" || slurmd -f "$conf" || skip "slurmd did not start (see $D/slurmd.log)"
for _ in $(seq 100); do
  state="$(sinfo -h -N -o %t 2>/dev/null | head -n1 || true)"
  case "$state" in idle*|mix*|alloc*) echo "slurm-up: node $host $state; export SLURM_CONF=$conf"; exit 0 ;; esac
  sleep 0.2
done
skip "the node did not come up (state '${state:-none}', see $D/slurmctld.log and $D/slurmd.log)"
