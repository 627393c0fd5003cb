#!/usr/bin/env bash
# Brings up a single-node Slurm cluster on this machine (Debian bookworm's
# slurm-wlm with munge), for trying examples/slurm/ without a cluster:
# installs the packages when missing, makes a munge key, writes
# /etc/slurm/slurm.conf for this host (all its cores, one partition
# `debug`), starts munged, slurmctld and slurmd as plain daemons (no
# systemd needed: containers and VMs without an init work too), and waits
# until `sinfo` shows the node idle. Run as root. Idempotent: run it again
# after a reboot; `--stop` stops the daemons.
#
#   sudo scripts/slurm-single-node.sh
#   examples/slurm/submit.sh --default 4 $PWD/suite-out
#   squeue; sacct is not configured (no accounting database): use squeue / scontrol show job
set -euo pipefail

if [ "${1:-}" = "--stop" ]; then
  pkill -x slurmd || true
  pkill -x slurmctld || true
  pkill -x munged || true
  echo "stopped slurmd, slurmctld, munged"
  exit 0
fi
[ "$(id -u)" = 0 ] || { echo "run as root (it installs packages and starts daemons)" >&2; exit 1; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge
fi

host=$(hostname -s)
cpus=$(nproc)
# Slurm refuses a node that reports less memory than configured: leave 10%.
mem_mb=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)

# munge: a key only root and munge read, and its run and log folders.
install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 0400 /etc/munge/munge.key
if ! pgrep -x munged >/dev/null; then
  runuser -u munge -- /usr/sbin/munged
fi
munge -n | unmunge >/dev/null  # fails here if munge does not work

install -d -m 0755 /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
cat > /etc/slurm/slurm.conf <<EOF
# Written by oit's scripts/slurm-single-node.sh: one node, this host.
ClusterName=oit
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
# No cgroups: plain process tracking and no task binding, so that it runs
# in containers too.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF

pgrep -x slurmctld >/dev/null || slurmctld
pgrep -x slurmd >/dev/null || slurmd

for _ in $(seq 1 30); do
  state=$(sinfo -h -N -o '%T' 2>/dev/null | head -1 || true)
  case "$state" in
    idle|mixed|allocated)
      echo "slurm is up: node $host ($cpus CPUs, ${mem_mb} MB), partition debug, state $state"
      sinfo
      exit 0
      ;;
    down*|drain*)
      scontrol update nodename="$host" state=resume 2>/dev/null || true
      ;;
  esac
  sleep 1
done
echo "slurm did not come up; see /var/log/slurm/slurmctld.log and slurmd.log" >&2
sinfo >&2 || true
exit 1
