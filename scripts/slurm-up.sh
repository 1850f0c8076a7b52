#!/usr/bin/env bash
# Brings up a single-node Slurm cluster on this machine for the tests (docs/cluster.md):
# its own munged, slurmctld and slurmd, all state under DIR, configured for this machine's
# cores and memory, on ports of its own so that it leaves any other Slurm alone.
# usage: scripts/slurm-up.sh DIR [CTLD_PORT]     stop it with scripts/slurm-down.sh DIR
# The ports (CTLD_PORT and the one above it, for slurmd) default to a pair in 16800-18799
# picked from DIR's path, so that clusters of two build directories do not collide.
# Writes DIR/slurm.conf (point SLURM_CONF at it) and, where the cluster cannot be brought
# up because this is not root or Slurm is not installed, DIR/unavailable with the reason
# (and exits 0: the tests that need Slurm read it and skip).
set -euo pipefail
dir=$(mkdir -p "$1" && cd "$1" && pwd)
port=${2:-$(( 16800 + $(printf '%s' "$dir" | cksum | cut -d' ' -f1) % 1000 * 2 ))}
rm -f "$dir/unavailable"
unavailable() { echo "$*" > "$dir/unavailable"; echo "slurm-up: $*" >&2; exit 0; }
[ "$(id -u)" = 0 ] || unavailable "not root: slurmd must run as root to start tasks"
for cmd in munged slurmctld slurmd sbatch squeue scancel; do
  command -v "$cmd" >/dev/null || [ -x "/usr/sbin/$cmd" ] ||
    unavailable "$cmd is not installed (scripts/install-deps.sh installs slurm-wlm and munge)"
done
"$(dirname "$0")/slurm-down.sh" "$dir" 2>/dev/null || true
rm -rf "$dir/state" "$dir/spool"  # a fresh cluster: no jobs left from an earlier run
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
chmod 700 "$dir/munge"
[ -f "$dir/munge/munge.key" ] || { dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none; }
chmod 400 "$dir/munge/munge.key"
/usr/sbin/munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/seed"

node=$(hostname -s)
cpus=$(nproc)
memory_MB=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 9 / 10 ))
cat > "$dir/slurm.conf" <<CONF
ClusterName=granudamp-test
SlurmctldHost=$node
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
# No cgroups: a container need not offer them to a test.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
DefMemPerCPU=512
SchedulerType=sched/backfill
# Short intervals: the tests' tasks last seconds. Finished tasks stay visible to squeue
# for MinJobAge seconds, which is how the owner learns how a task ended without sacct.
SchedulerParameters=sched_interval=1,defer_batch
MinJobAge=300
KillWait=2
InactiveLimit=0
ReturnToService=2
MpiDefault=none
NodeName=$node CPUs=$cpus RealMemory=$memory_MB State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
export SLURM_CONF=$dir/slurm.conf
/usr/sbin/slurmctld -f "$dir/slurm.conf"
/usr/sbin/slurmd -f "$dir/slurm.conf"
for _ in $(seq 1 60); do
  if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "slurm-up: $node with $cpus CPUs and $memory_MB MB up; SLURM_CONF=$dir/slurm.conf" >&2
    exit 0
  fi
  sleep 0.5
done
echo "slurm-up: the node did not come up; logs in $dir/log" >&2
tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
exit 1
