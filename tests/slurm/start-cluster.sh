#!/usr/bin/env bash
# Starts a one-node Slurm cluster for the tests, as root: munged, slurmctld and slurmd from a
# generated slurm.conf, every state, spool, log and socket file under DIR.
#   tests/slurm/start-cluster.sh DIR      # then: export SLURM_CONF=DIR/slurm.conf
#   tests/slurm/stop-cluster.sh DIR       # stops each daemon by its pid
# Needs Debian's slurmd, slurmctld, slurm-client and munge. Ports: SHOAL_SLURM_PORT (default
# 6817) for slurmctld and the next one for slurmd.
set -euo pipefail
dir="${1:?usage: start-cluster.sh DIR}"
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
port="${SHOAL_SLURM_PORT:-6817}"
for tool in munged slurmctld slurmd sbatch; do
  command -v "$tool" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin"
  command -v "$tool" >/dev/null 2>&1 || { echo "start-cluster: $tool not found" >&2; exit 3; }
done
if [ "$(id -u)" != 0 ]; then
  echo "start-cluster: the daemons must run as root" >&2
  exit 3
fi
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
chmod 0700 "$dir" "$dir/munge"

# munge: its own key and socket, so that no system munged is needed or disturbed.
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$dir/munge/munge.key"
munged --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
  --seed-file="$dir/munge/munge.seed"

cpus="$(nproc)"
mem_mb="$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)"
host="$(hostname -s)"
cat > "$dir/slurm.conf" <<CONF
ClusterName=shoaltest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/%n
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2,bf_interval=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
MinJobAge=600
KillWait=5
InactiveLimit=0
NodeName=shoal-node NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=shoal-node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -i -f "$SLURM_CONF"
slurmd -N shoal-node -f "$SLURM_CONF"

# Ready when the node accepts jobs.
for _ in $(seq 1 60); do
  if sinfo -h -N -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "slurm is up: SLURM_CONF=$SLURM_CONF ($cpus CPUs, $mem_mb MB)"
    exit 0
  fi
  sleep 0.5
done
echo "start-cluster: the node did not become idle; logs in $dir/log" >&2
sinfo -N >&2 || true
exit 4
