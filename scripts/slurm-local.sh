#!/usr/bin/env bash
# A throwaway single-node SLURM cluster on 127.0.0.1, for testing the Snakemake SLURM profile.
#
#   scripts/slurm-local.sh start    install slurm-wlm + munge if missing, write the config into the
#                                   state dir, start munged, slurmctld, slurmd; wait for `idle`
#   scripts/slurm-local.sh status   daemons alive? sinfo / squeue
#   scripts/slurm-local.sh stop     cancel jobs, stop slurmd, slurmctld, munged; no daemon left
#   scripts/slurm-local.sh env      print `export SLURM_CONF=...` for clients (sbatch, sinfo, ...)
#
# Everything lives in one state dir, $SLURM_LOCAL_DIR (default /tmp/granular-slurm-local):
#   slurm.conf cgroup.conf env   munge/ (key, socket, pid, log)   ctld/ spool/   log/
#   log/jobcomp.txt              one line per finished job (JobId, JobName, JobState, ...): the
#                                record that jobs really ran (there is no slurmdbd, so no sacct)
# Nothing is written to /etc: clients find the cluster through SLURM_CONF (see `env`), munge talks
# over the state dir's socket (AuthInfo=socket=...), and the ports are picked free at start, so it
# never collides with a real /etc/slurm or another developer's test cluster on the same machine.
# Runs as root (SlurmUser=root), as CI does. No cgroups are used, so it runs in containers and
# chroots where /sys/fs/cgroup is not mounted: proctrack/linuxproc, task/none, jobacct_gather/none,
# and cgroup.conf's CgroupPlugin=cgroup/v1 (see write_config).
#
# Environment: SLURM_LOCAL_DIR, SLURM_LOCAL_CPUS (default min(2, nproc)),
#              SLURM_LOCAL_MEM_MB (default half of MemTotal, at most 8000, at least 2000),
#              SLURM_LOCAL_TIMEOUT (seconds to wait for the node to become idle, default 60).
set -euo pipefail

S=${SLURM_LOCAL_DIR:-/tmp/granular-slurm-local}
CONF=$S/slurm.conf
PKGS=(slurm-wlm munge)
HOST=$(hostname -s)

log() { echo "slurm-local: $*" >&2; }
die() { log "$*"; exit 1; }

install_missing() {
  local installed missing=() p
  # dpkg-query exits 1 for a package it has never seen: not an error here
  installed=$( (dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${PKGS[@]}" 2>/dev/null || true) | awk '$2 == "installed" {print $1}')
  for p in "${PKGS[@]}"; do grep -qx "$p" <<<"$installed" || missing+=("$p"); done
  [ ${#missing[@]} -eq 0 ] && return 0
  [ "$(id -u)" -eq 0 ] || die "need root to install ${missing[*]}"
  log "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # Debian's postinst would try to start the daemons through systemd/init: there is none, and we
  # start our own below, so forbid service starts during the install (policy-rc.d exit 101).
  local prc=/usr/sbin/policy-rc.d created=0
  if [ ! -e $prc ]; then printf '#!/bin/sh\nexit 101\n' >$prc; chmod +x $prc; created=1; fi
  # another apt run on the shared machine holds the dpkg lock: wait for it instead of failing
  local apt=(apt-get -o DPkg::Lock::Timeout=600 -y --no-install-recommends)
  local ok=1
  "${apt[@]}" install "${missing[@]}" >&2 ||
    { apt-get -o DPkg::Lock::Timeout=600 update >&2 && "${apt[@]}" install "${missing[@]}" >&2; } || ok=0
  [ $created -eq 0 ] || rm -f $prc
  [ $ok -eq 1 ] || die "apt-get install ${missing[*]} failed"
}

free_ports() {  # two free TCP ports on 127.0.0.1
  /usr/bin/python3 - <<'EOF'
import socket
socks = [socket.socket() for _ in range(2)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(" ".join(str(s.getsockname()[1]) for s in socks))
EOF
}

tails() {  # tails DAEMON...: the last 20 lines of each daemon's log file and of its stdout/stderr
  local d f any=0
  for d in "$@"; do
    for f in "$S/log/$d.log" "$S/log/$d.out"; do
      [ -s "$f" ] && { echo "==> $f <=="; tail -n 20 "$f"; any=1; }
    done
  done
  [ $any -eq 1 ] || echo "(no $* log written in $S/log)"
}

pid_of() { [ -s "$1" ] && cat "$1" 2>/dev/null || true; }
alive() { local p; p=$(pid_of "$1"); [ -n "$p" ] && kill -0 "$p" 2>/dev/null; }

write_config() {
  local ports cpus mem total
  read -r -a ports <<<"$(free_ports)"
  cpus=${SLURM_LOCAL_CPUS:-$(( $(nproc) < 2 ? $(nproc) : 2 ))}
  total=$(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo)
  mem=${SLURM_LOCAL_MEM_MB:-$(( total / 2 < 8000 ? total / 2 : 8000 ))}
  [ "$mem" -ge 2000 ] || mem=2000   # the workflow's largest request (percus_yevick mem_mb=2000)
  mkdir -p "$S"/{munge,ctld,spool,log}
  chmod 700 "$S/munge"
  cat >"$CONF" <<EOF
# Written by scripts/slurm-local.sh: a single-node test cluster on 127.0.0.1, no accounting DB.
ClusterName=granular-local
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=${ports[0]}
SlurmdPort=${ports[1]}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$S/munge/munge.socket
StateSaveLocation=$S/ctld
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$S/slurmctld.pid
SlurmdPidFile=$S/slurmd.pid
SlurmctldLogFile=$S/log/slurmctld.log
SlurmdLogFile=$S/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
SlurmdParameters=config_overrides
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$S/log/jobcomp.txt
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=600
KillWait=5
Waittime=0
NodeName=$HOST NodeAddr=127.0.0.1 NodeHostname=$HOST CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
  # slurmd (22.05) loads a cgroup plugin at start whatever ProctrackType and
  # TaskPlugin say. The default, CgroupPlugin=autodetect, stats /sys/fs/cgroup and fails where it
  # is not mounted ("No filesystem mounted on /sys/fs/cgroup", slurmd exits). cgroup/v1 is loaded
  # without touching the file system, and nothing here calls it: it works on hosts with cgroup v1,
  # v2 or none.
  cat >"$S/cgroup.conf" <<EOF
# Written by scripts/slurm-local.sh. No cgroup is used (proctrack/linuxproc, task/none,
# jobacct_gather/none); cgroup/v1 only keeps slurmd from probing /sys/fs/cgroup at start.
CgroupPlugin=cgroup/v1
CgroupAutomount=no
ConstrainCores=no
ConstrainRAMSpace=no
EOF
  echo "export SLURM_CONF=$CONF" >"$S/env"
}

wait_idle() {
  local t=${SLURM_LOCAL_TIMEOUT:-60} i state=""
  for ((i = 0; i < t * 2; i++)); do
    state=$(SLURM_CONF=$CONF sinfo -h -N -n "$HOST" -o '%T' 2>/dev/null || true)
    [ "$state" = idle ] && return 0
    alive "$S/slurmctld.pid" || die "slurmctld died; its log's last lines:$(echo; tails slurmctld)"
    # slurmd writes its pid file only once it is up; until then the pid is the one we recorded.
    alive "$S/slurmd.launch.pid" || alive "$S/slurmd.pid" || die "slurmd died; its log's last lines:$(echo; tails slurmd)"
    sleep 0.5
  done
  die "node $HOST not idle after ${t}s (state '${state}'); the logs' last lines:$(echo; tails slurmctld slurmd)"
}

start() {
  install_missing
  if alive "$S/slurmctld.pid" || alive "$S/slurmd.pid" || alive "$S/munge/munged.pid"; then
    die "a cluster is already running from $S (run: $0 stop)"
  fi
  # Reuse the state dir only if it is empty or one of ours (never wipe an arbitrary directory).
  if [ -d "$S" ] && [ -n "$(ls -A "$S")" ]; then
    grep -qs '^# Written by scripts/slurm-local.sh' "$CONF" || die "$S is not empty and not a slurm-local state dir"
    rm -rf "$S"
  fi
  mkdir -p "$S"
  write_config
  # munge: a fresh key, our own socket/pid/log/seed (the system's /run/munge is left alone).
  mungekey --create --keyfile="$S/munge/munge.key" --force >/dev/null 2>&1 ||
    { dd if=/dev/urandom of="$S/munge/munge.key" bs=1024 count=1 status=none; }
  chmod 400 "$S/munge/munge.key"
  munged --force --key-file="$S/munge/munge.key" --socket="$S/munge/munge.socket" \
    --pid-file="$S/munge/munged.pid" --log-file="$S/munge/munged.log" --seed-file="$S/munge/munged.seed" \
    || die "munged failed to start: $(tail -n 5 "$S/munge/munged.log" 2>/dev/null)"
  local i
  for ((i = 0; i < 50; i++)); do [ -S "$S/munge/munge.socket" ] && break; sleep 0.1; done
  munge -S "$S/munge/munge.socket" -n | unmunge -S "$S/munge/munge.socket" >/dev/null ||
    die "munge round trip failed"
  # The daemons in the foreground (-D), detached by setsid so the caller's signals and terminal
  # do not reach them; stdout/stderr kept next to their log files.
  export SLURM_CONF=$CONF SLURM_LOCAL_DAEMON=$S   # the mark `stop` finds leftovers by
  setsid slurmctld -D -i -f "$CONF" >"$S/log/slurmctld.out" 2>&1 </dev/null &
  echo $! >"$S/slurmctld.launch.pid"
  setsid slurmd -D -f "$CONF" -N "$HOST" >"$S/log/slurmd.out" 2>&1 </dev/null &
  echo $! >"$S/slurmd.launch.pid"
  unset SLURM_LOCAL_DAEMON
  # Until the daemons write their own pid files, the launch pids are the daemons (setsid execs).
  # Not `cp`: when slurmctld creates its pid file between cp's stat and its O_EXCL open, cp fails
  # with "File exists" (seen once under load). Both hold the same pid, so the race is harmless.
  [ -s "$S/slurmctld.pid" ] || cat "$S/slurmctld.launch.pid" >"$S/slurmctld.pid" 2>/dev/null || true
  wait_idle
  log "up: node $HOST idle, partition debug; state in $S; clients: source $S/env (SLURM_CONF=$CONF)"
}

stop_pid() {  # stop_pid NAME PIDFILE...: TERM, wait up to 15 s, then KILL
  local name=$1 f p i pids=()
  shift
  for f in "$@"; do p=$(pid_of "$f"); [ -n "$p" ] && kill -0 "$p" 2>/dev/null && pids+=("$p"); done
  [ ${#pids[@]} -eq 0 ] && return 0
  kill -TERM "${pids[@]}" 2>/dev/null || true
  for ((i = 0; i < 150; i++)); do
    kill -0 "${pids[@]}" 2>/dev/null || { log "stopped $name"; return 0; }
    sleep 0.1
  done
  log "$name did not stop on TERM: KILL"
  kill -KILL "${pids[@]}" 2>/dev/null || true
}

leftovers() {  # pids of this cluster's processes still alive: daemons, slurmstepd, jobs
  # The daemons are started with SLURM_LOCAL_DAEMON=$S in their environment (slurmstepd inherits it
  # from slurmd); their descendants are the jobs. The caller's own process tree is never listed.
  /usr/bin/python3 -c '
import os, sys
mark = ("SLURM_LOCAL_DAEMON=" + sys.argv[1]).encode()
parent, roots = {}, set()
for d in os.listdir("/proc"):
    if not d.isdigit():
        continue
    try:
        with open(f"/proc/{d}/stat", "rb") as f:
            parent[int(d)] = int(f.read().rsplit(b")", 1)[1].split()[1])
        with open(f"/proc/{d}/environ", "rb") as f:
            if mark in f.read().split(b"\0"):
                roots.add(int(d))
    except (OSError, IndexError, ValueError):
        pass
mine, p = set(), os.getpid()
while p > 1 and p not in mine:
    mine.add(p)
    p = parent.get(p, 0)
def ours(p):
    seen = set()
    while p > 1 and p not in seen:
        if p in roots:
            return True
        seen.add(p)
        p = parent.get(p, 0)
    return False
print(" ".join(str(p) for p in sorted(parent) if p not in mine and ours(p)))
' "$S"
}

stop() {
  [ -d "$S" ] || { log "nothing to stop ($S does not exist)"; return 0; }
  if alive "$S/slurmctld.pid"; then
    SLURM_CONF=$CONF timeout 10 scancel --full -u root >/dev/null 2>&1 || true
    local i
    for ((i = 0; i < 20; i++)); do
      [ -z "$(SLURM_CONF=$CONF squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
  stop_pid slurmd "$S/slurmd.pid" "$S/slurmd.launch.pid"
  stop_pid slurmctld "$S/slurmctld.pid" "$S/slurmctld.launch.pid"
  local left p
  left=$(leftovers)
  if [ -n "$left" ]; then
    log "killing leftover job processes: $(echo $left)"
    for p in $left; do kill -KILL "$p" 2>/dev/null || true; done
  fi
  stop_pid munged "$S/munge/munged.pid"
  rm -f "$S/munge/munge.socket" "$S/munge/munge.socket.lock"
}

status() {
  local rc=0 d
  for d in slurmctld:slurmctld.pid slurmd:slurmd.pid munged:munge/munged.pid; do
    if alive "$S/${d#*:}"; then echo "${d%%:*}: running (pid $(pid_of "$S/${d#*:}"))"; else echo "${d%%:*}: not running"; rc=1; fi
  done
  if [ $rc -eq 0 ]; then SLURM_CONF=$CONF sinfo -N -l; SLURM_CONF=$CONF squeue; fi
  return $rc
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  env) [ -f "$S/env" ] && cat "$S/env" || die "no cluster config in $S" ;;
  *) echo "usage: $0 start|stop|status|env   (state dir \$SLURM_LOCAL_DIR, default $S)" >&2; exit 2 ;;
esac
