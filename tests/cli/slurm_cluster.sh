# shellcheck shell=bash
# SPDX-License-Identifier: GPL-3.0-or-later
# A private single-node SLURM cluster with accounting, for tests that need a
# real scheduler (sbatch, srun inside jobs, sacct with MaxRSS).  Source this
# file, then:
#
#   trap slurm_cluster_stop EXIT         # first: safe before/after a failed start
#   slurm_cluster_start DIR || exit $?   # 77: cannot run here (skip)
#   sbatch ...; sacct ...                # SLURM_CONF now points at DIR
#
# After a successful start these are exported: SLURM_CONF (DIR/slurm.conf),
# FOVEA_SLURM_CLUSTER, FOVEA_SLURM_ACCOUNT, FOVEA_SLURM_PARTITION (the names
# to hand to sbatch / Snakemake), and PATH starts with DIR/bin (wrappers of
# srun, sbatch, sacct, ... that default SLURM_CONF to DIR; see _sc_wrappers).
# Call both functions in the test's own shell (not in $(...) or a pipe), so
# these variables reach it.  Optional knobs, read by slurm_cluster_start:
#   FOVEA_SLURM_CLUSTER  cluster name       [fovea-test]
#   FOVEA_SLURM_ACCOUNT  account for jobs   [fovea]
#   FOVEA_SLURM_PARTITION partition name    [main]
#   FOVEA_SLURM_TIMEOUT  seconds to wait for each daemon [60]
#   FOVEA_SLURM_KEEP=1   slurm_cluster_stop keeps the database and state
#
# Everything lives under DIR: munge key/socket, a MariaDB data directory
# reached only through a unix socket (--skip-networking), slurmdbd,
# slurmctld and slurmd on free TCP ports on 127.0.0.1 (never the default
# 6817-6819, so a real SLURM on the machine is not disturbed), logs in DIR/log
# (only the two unix sockets move to /tmp/slurmc.XXXXXX when DIR is too deep
# or not enterable by all).
# Nothing in /etc is read or written.  A plain `sbatch --wrap 'srun ...'`
# finds the private cluster because slurmstepd puts SLURM_CONF (slurmd's own
# -f file) into every job's environment, even with --export=NONE (checked
# with SLURM 22.05.8).  Snakemake's jobstep executor, however, deletes
# SLURM_CONF before its inner srun; the DIR/bin wrappers, which reach the job
# through PATH, put it back, so /etc/slurm/slurm.conf is not needed either.
#
# Daemons run in the foreground (-D/-F) as background jobs of the calling
# shell, so their PIDs are known exactly; they are recorded in DIR/NAME.pid
# together with the process name, and slurm_cluster_stop kills exactly those
# PIDs (after checking /proc/PID/comm so a recycled PID is never hit), never
# by name.  It needs root for slurmd to start jobs as other users, but works
# for the invoking user's own jobs otherwise; packages are installed with
# apt-get only when running as root.

_SC_DIR=""               # DIR of the running cluster, for slurm_cluster_stop
_SC_DAEMONS="munged mariadbd slurmdbd slurmctld slurmd"   # start order
_SC_PACKAGES="slurm-wlm slurmdbd munge mariadb-server"

_sc_say() { echo "slurm_cluster: $*" >&2; }

# Absolute path of a program, also from /usr/sbin and /sbin which are not on a
# normal user's PATH; empty (and status 1) when it is not installed.
_sc_which() {
  local p
  p=$(command -v "$1" 2>/dev/null) && { echo "$p"; return 0; }
  for p in /usr/sbin/"$1" /sbin/"$1"; do
    [ -x "$p" ] && { echo "$p"; return 0; }
  done
  return 1
}

# The programs the cluster needs; prints the missing ones.
_sc_missing_commands() {
  local c missing=""
  for c in munged munge unmunge mariadb-install-db slurmdbd slurmctld slurmd \
           sacctmgr sacct sinfo scontrol squeue scancel sbatch srun timeout; do
    _sc_which "$c" >/dev/null || missing="$missing $c"
  done
  _sc_which mariadbd >/dev/null || _sc_which mysqld >/dev/null || missing="$missing mariadbd"
  echo "${missing# }"
}

# Debian packages that are not installed (dpkg's view), empty elsewhere.
_sc_missing_packages() {
  local p st missing=""
  command -v dpkg-query >/dev/null 2>&1 || return 0
  for p in $_SC_PACKAGES; do
    st=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null) || st=""
    case $st in *" installed") ;; *) missing="$missing $p" ;; esac
  done
  echo "${missing# }"
}

# Install what is missing (root on Debian only).  Returns 77 with a one-line
# reason when that is impossible (not root, no apt-get), so the calling test
# is skipped, and 1 when an install as root fails.
_sc_install() {
  local pkgs cmds log=$1 rc=0 policy=/usr/sbin/policy-rc.d ours=""
  pkgs=$(_sc_missing_packages)
  cmds=$(_sc_missing_commands)
  [ -z "$pkgs" ] && [ -z "$cmds" ] && return 0
  [ -n "$pkgs" ] || pkgs=$_SC_PACKAGES     # commands gone though dpkg disagrees
  if [ "$(id -u)" -ne 0 ]; then
    echo "slurm_cluster: skip: not root and missing ${pkgs} (commands: ${cmds:-none})"
    return 77
  fi
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "slurm_cluster: skip: no apt-get to install ${pkgs}"
    return 77
  fi
  # The packages' postinst scripts would start the system's munged and
  # mariadbd (outside our control, and never stopped); a policy-rc.d that
  # answers 101 forbids that, as in Docker images.  Only ours is removed.
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\n# written by slurm_cluster.sh for one apt-get run\nexit 101\n' >"$policy" &&
      chmod 755 "$policy" && ours=1
  fi
  # shellcheck disable=SC2086  # word splitting of the package list is wanted
  { DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs
  } >"$log" 2>&1 || rc=$?
  [ -n "$ours" ] && rm -f "$policy"
  # As root on Debian the test must run: a failed install fails it (CI must not pass by skipping).
  if [ "$rc" -ne 0 ]; then
    echo "slurm_cluster: apt-get install ${pkgs} failed (exit ${rc}), see ${log}"
    return 1
  fi
  cmds=$(_sc_missing_commands)
  if [ -n "$cmds" ]; then
    echo "slurm_cluster: still missing after apt-get: ${cmds}"
    return 1
  fi
  return 0
}

# TCP ports something on this machine already uses (any state, IPv4 and
# IPv6), one per line; read from /proc so neither ss nor netstat is needed.
_sc_used_ports() {
  local f _ local_addr
  for f in /proc/net/tcp /proc/net/tcp6; do
    [ -r "$f" ] || continue
    while read -r _ local_addr _; do
      case $local_addr in *:*) echo $((16#${local_addr##*:})) ;; esac
    done <"$f"
  done
}

# N distinct free ports below the kernel's ephemeral range (so outgoing
# connections cannot take them between our check and the daemon's bind).
_sc_free_ports() {
  local n=$1 used picked="" port tries=0
  used=" $(_sc_used_ports | tr '\n' ' ') "
  while [ "$n" -gt 0 ] && [ "$tries" -lt 1000 ]; do
    tries=$((tries + 1))
    port=$((20000 + RANDOM % 12000))
    case "$used $picked " in *" $port "*) continue ;; esac
    picked="$picked $port"
    n=$((n - 1))
  done
  echo "${picked# }"
}

# True when PID is alive (not a zombie) and runs program COMM; the name
# check guards against a recycled PID from an earlier, dead cluster.
_sc_alive() {
  local pid=$1 comm=$2 stat state c
  [ -n "$pid" ] && [ -r "/proc/$pid/stat" ] || return 1
  { read -r stat <"/proc/$pid/stat"; } 2>/dev/null || return 1
  state=${stat##*) }; state=${state%% *}
  [ "$state" != Z ] && [ "$state" != X ] || return 1
  { read -r c <"/proc/$pid/comm"; } 2>/dev/null || return 1
  [ "$c" = "${comm:0:15}" ]
}

# True when every directory from / down to DIR is searchable by others.
_sc_all_can_enter() {
  local d=$1 mode
  while [ -n "$d" ] && [ "$d" != / ]; do
    mode=$(stat -c %A "$d" 2>/dev/null) || return 1
    case $mode in d????????[xt]) ;; *) return 1 ;; esac
    d=${d%/*}
  done
  return 0
}

# PID and program name recorded for daemon NAME ("" when none).
_sc_pid_of() {
  local f=$1/$2.pid pid="" comm=""
  [ -r "$f" ] && read -r pid comm <"$f"
  echo "$pid $comm"
}

# Start daemon NAME (program COMM) in the background with stdin from
# /dev/null and its own stdout/stderr in DIR/log/NAME.out (so it never holds
# the test's pipes open, which would make ctest wait for it), and record
# "PID COMM" in DIR/NAME.pid.  disown: bash would otherwise print a
# "Terminated" line for it when it is stopped.
_sc_spawn() {
  local dir=$1 name=$2 comm=$3
  shift 3
  local pid i c
  "$@" </dev/null >>"$dir/log/$name.out" 2>&1 &
  pid=$!
  echo "$pid $comm" >"$dir/$name.pid"
  disown "$pid" 2>/dev/null || true
  # Until exec the child is still called bash (or env); give it a moment so
  # _sc_alive's name check does not mistake that for a dead daemon.
  for ((i = 0; i < 50; i++)); do
    c=""; { read -r c <"/proc/$pid/comm"; } 2>/dev/null || break
    [ "$c" = "${comm:0:15}" ] && break
    sleep 0.02
  done
}

# Wait up to FOVEA_SLURM_TIMEOUT seconds for the command after -- to succeed
# while daemon NAME stays alive; on failure name the log file and show its end.
_sc_wait() {
  local dir=$1 name=$2 what=$3 log=$4 pid comm deadline
  shift 5                      # the 5th argument is the literal --
  read -r pid comm <<<"$(_sc_pid_of "$dir" "$name")"
  deadline=$((SECONDS + ${FOVEA_SLURM_TIMEOUT:-60}))
  while ! "$@" >/dev/null 2>&1; do
    if ! _sc_alive "$pid" "$comm"; then
      if [ "$log" = "$dir/log/$name.out" ]; then
        _sc_say "$name exited while waiting for $what; see $log"
      else
        _sc_say "$name exited while waiting for $what; see $log and $dir/log/$name.out"
      fi
      tail -n 15 "$log" "$dir/log/$name.out" 2>/dev/null | sed 's/^/  /' >&2
      return 1
    fi
    if [ "$SECONDS" -ge "$deadline" ]; then
      _sc_say "timed out after ${FOVEA_SLURM_TIMEOUT:-60}s waiting for $what; see $log"
      tail -n 15 "$log" 2>/dev/null | sed 's/^/  /' >&2
      return 1
    fi
    sleep 0.2
  done
  return 0
}

# Readiness probes (run by _sc_wait; they see the exported SLURM_CONF).
_sc_munge_ok() { munge -n -S "$1" | unmunge -S "$1"; }
_sc_mysql_ok() { [ -S "$1" ] && grep -q 'ready for connections' "$2"; }
_sc_node_idle() {
  [ "$(timeout 10 sinfo -h -N -n "$1" -o %T 2>/dev/null)" = idle ]
}

# slurmstepd processes of this cluster: slurmd passes its environment, and
# so SLURM_CONF=DIR/slurm.conf, to every slurmstepd it starts.
_sc_stepds() {
  local dir=$1 p c
  for p in /proc/[0-9]*; do
    c=""; { read -r c <"$p/comm"; } 2>/dev/null
    [ "$c" = slurmstepd ] || continue
    # (2> first: the process may be gone by the time the file is opened)
    tr '\0' '\n' 2>/dev/null <"$p/environ" | grep -qxF "SLURM_CONF=$dir/slurm.conf" &&
      echo "${p#/proc/}"
  done
  return 0
}

# PID and all its descendants, from one snapshot of the parent PIDs in /proc
# (breadth first, so the order is parent before child).
_sc_tree() {
  local p stat rest i j
  local -a queue=("$1") pids=() ppids=()
  for p in /proc/[0-9]*; do
    { read -r stat <"$p/stat"; } 2>/dev/null || continue
    rest=${stat##*) }          # after "(comm)", which may contain blanks
    rest=${rest#* }            # drop the state letter
    pids+=("${p#/proc/}")
    ppids+=("${rest%% *}")
  done
  i=0
  while [ "$i" -lt "${#queue[@]}" ]; do
    for j in "${!pids[@]}"; do
      [ "${ppids[j]}" = "${queue[i]}" ] && queue+=("${pids[j]}")
    done
    i=$((i + 1))
  done
  echo "${queue[*]}"
}

# Stop daemon NAME of DIR: SIGTERM, up to 10 s for a clean exit, then SIGKILL.
_sc_kill() {
  local dir=$1 name=$2 pid comm i
  read -r pid comm <<<"$(_sc_pid_of "$dir" "$name")"
  if _sc_alive "$pid" "$comm"; then
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do
      _sc_alive "$pid" "$comm" || break
      sleep 0.1
    done
    if _sc_alive "$pid" "$comm"; then
      _sc_say "$name (pid $pid) ignored SIGTERM for 10 s; killing it"
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  rm -f "$dir/$name.pid"
}

slurm_cluster_start() {
  if [ $# -ne 1 ] || [ -z "$1" ]; then
    _sc_say "usage: slurm_cluster_start DIR"
    return 2
  fi
  local dir rc name pid comm sock
  local cluster=${FOVEA_SLURM_CLUSTER:-fovea-test}
  local account=${FOVEA_SLURM_ACCOUNT:-fovea}
  local partition=${FOVEA_SLURM_PARTITION:-main}
  if ! mkdir -p "$1" || ! dir=$(cd "$1" && pwd -P); then
    _sc_say "cannot create $1"
    return 1
  fi

  # A second start over a running cluster would orphan its daemons (one
  # cluster per shell: slurm_cluster_stop without DIR stops the last one).
  if [ -n "${_SC_DIR:-}" ] && [ "$_SC_DIR" != "$dir" ]; then
    _sc_say "a cluster in $_SC_DIR is still running; call slurm_cluster_stop first"
    return 1
  fi
  for name in $_SC_DAEMONS; do
    read -r pid comm <<<"$(_sc_pid_of "$dir" "$name")"
    if _sc_alive "$pid" "$comm"; then
      _sc_say "$name of a cluster in $dir is still running (pid $pid); call slurm_cluster_stop first"
      return 1
    fi
  done
  # Fresh state every time: an old database or StateSaveLocation would bring
  # back jobs and node states of the previous run.
  rm -rf "${dir:?}/mysql" "$dir/state" "$dir/spool" "$dir/run" "$dir/munge" "$dir/log" \
         "${dir:?}/bin" "$dir"/*.pid "$dir/slurm.conf" "$dir/slurmdbd.conf" "$dir/sockdir"
  mkdir -p "$dir/log" || return 1

  rc=0; _sc_install "$dir/log/apt.log" || rc=$?
  [ "$rc" -eq 0 ] || return "$rc"

  # munged refuses a socket directory that not everybody can enter (clients
  # of all users connect to it); DIR itself must be enterable for that.
  chmod 755 "$dir" || return 1
  mkdir -m 700 "$dir/mysql" "$dir/state" "$dir/munge" && mkdir -m 755 "$dir/spool" || return 1
  # Unix socket paths are limited to 108 bytes, and munged wants every
  # directory above its socket enterable by all; a deep DIR (a ctest build
  # tree) or one under a private home gets its sockets in /tmp instead.
  sock=$dir/run
  if [ ${#sock} -gt 80 ] || ! _sc_all_can_enter "$dir"; then
    sock=$(mktemp -d /tmp/slurmc.XXXXXX) || return 1
    echo "$sock" >"$dir/sockdir"
  else
    mkdir -p "$sock" || return 1
  fi
  chmod 755 "$sock" || return 1
  _SC_DIR=$dir          # from here on slurm_cluster_stop knows what to clean
  rc=0
  _sc_boot "$dir" "$sock" "$cluster" "$account" "$partition" && _sc_wrappers "$dir" || rc=$?
  if [ "$rc" -ne 0 ]; then
    slurm_cluster_stop "$dir"
    return "$rc"
  fi
  export FOVEA_SLURM_CLUSTER=$cluster FOVEA_SLURM_ACCOUNT=$account FOVEA_SLURM_PARTITION=$partition
  # Client wrappers first on PATH (see _sc_wrappers); sbatch --export=ALL
  # (Snakemake's choice, and the default) carries PATH into the jobs.
  _sc_path_remove "$dir/bin"
  export PATH="$dir/bin:$PATH"
  return 0
}

# DIR/bin/srun etc.: the SLURM client commands with SLURM_CONF defaulting to
# this cluster.  Needed because Snakemake's slurm-jobstep executor (0.6.1)
# deletes every SLURM_* variable but a few job ids, SLURM_CONF included,
# before it runs `srun` inside the batch job; that srun would then look for
# /etc/slurm/slurm.conf and DNS SRV records.  The wrappers keep /etc untouched.
_sc_wrappers() {
  local dir=$1 c real
  mkdir -p "$dir/bin" || return 1
  for c in srun sbatch salloc squeue scancel sacct sacctmgr sinfo scontrol sstat sshare sprio; do
    real=$(_sc_which "$c") || continue
    # A wrapper found first on PATH must not wrap itself (second start).
    case $real in "$dir/bin/"*) real=$(PATH=$(_sc_path_without "$dir/bin") _sc_which "$c") || continue ;; esac
    # shellcheck disable=SC2016  # $SLURM_CONF and $@ belong in the wrapper
    printf '#!/bin/sh\n# written by slurm_cluster.sh: default SLURM_CONF to the private test cluster\n: "${SLURM_CONF:=%s}"\nexport SLURM_CONF\nexec %s "$@"\n' \
      "$dir/slurm.conf" "$real" >"$dir/bin/$c" && chmod 755 "$dir/bin/$c" || return 1
  done
}

# PATH without the directory $1 (printed), and the same applied to PATH.
_sc_path_without() {
  local out="" d rest="$PATH:"
  while [ -n "$rest" ]; do
    d=${rest%%:*}; rest=${rest#*:}
    [ "$d" = "$1" ] || out="$out${out:+:}$d"
  done
  echo "$out"
}
_sc_path_remove() {
  case ":$PATH:" in *":$1:"*) PATH=$(_sc_path_without "$1") ;; esac
}

# The daemons, in dependency order; any failure returns 1 (the caller stops
# what was started).
_sc_boot() {
  local dir=$1 sock=$2 cluster=$3 account=$4 partition=$5
  local me host hw kv mariadbd ctld_port slurmd_port dbd_port
  me=$(id -un)
  host=$(hostname -s 2>/dev/null) || host=""
  [ -n "$host" ] || host=$(uname -n); host=${host%%.*}
  read -r ctld_port slurmd_port dbd_port <<<"$(_sc_free_ports 3)"

  # --- munge: own key and socket, so the system's munged (if any) is untouched.
  if ! "$(_sc_which mungekey || echo mungekey)" --create --bits=1024 \
         --keyfile="$dir/munge/munge.key" >/dev/null 2>&1; then
    (umask 077 && dd if=/dev/urandom of="$dir/munge/munge.key" bs=128 count=1 2>/dev/null) || return 1
  fi
  chmod 600 "$dir/munge/munge.key"
  # --num-threads: SLURM asks for 10 when its daemons and clients talk at once.
  _sc_spawn "$dir" munged munged "$(_sc_which munged)" -F --num-threads=10 \
    --socket="$sock/munge.sock" --pid-file="$sock/munged.pid" \
    --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" \
    --key-file="$dir/munge/munge.key"
  _sc_wait "$dir" munged "munged at $sock/munge.sock" "$dir/log/munged.out" -- \
    _sc_munge_ok "$sock/munge.sock" || return 1

  # --- MariaDB: private data directory, unix socket only (no TCP port to
  # clash with); --no-defaults keeps /etc/mysql out.  root (or the invoking
  # user) logs in through the socket's peer credentials, no password needed.
  mariadbd=$(_sc_which mariadbd || _sc_which mysqld)
  local -a dbuser=(--user="$me")
  [ "$me" = root ] || dbuser=(--auth-root-socket-user="$me")
  if ! "$(_sc_which mariadb-install-db)" --no-defaults --datadir="$dir/mysql" "${dbuser[@]}" \
         --skip-test-db --skip-name-resolve --innodb-log-file-size=16M \
         >"$dir/log/mariadb-install-db.log" 2>&1; then
    _sc_say "mariadb-install-db failed; see $dir/log/mariadb-install-db.log"
    return 1
  fi
  local -a runas=()
  [ "$me" = root ] && runas=(--user=root)   # mariadbd refuses root without it
  _sc_spawn "$dir" mariadbd "${mariadbd##*/}" "$mariadbd" --no-defaults "${runas[@]}" \
    --datadir="$dir/mysql" --socket="$sock/mysql.sock" --pid-file="$sock/mariadbd.pid" \
    --log-error="$dir/log/mariadbd.log" --skip-networking --skip-name-resolve \
    --innodb-log-file-size=16M --innodb-lock-wait-timeout=900
  _sc_wait "$dir" mariadbd "MariaDB at $sock/mysql.sock" "$dir/log/mariadbd.log" -- \
    _sc_mysql_ok "$sock/mysql.sock" "$dir/log/mariadbd.log" || return 1

  # --- configuration.  AuthInfo tells daemons and clients where our munged
  # listens; AccountingStoragePass does the same for connections to slurmdbd
  # (sacctmgr, sacct, slurmctld), which do not use AuthInfo.
  hw=""
  for kv in $(env -u SLURM_CONF "$(_sc_which slurmd)" -C 2>/dev/null | head -n 1); do
    case $kv in CPUs=* | Boards=* | SocketsPerBoard=* | CoresPerSocket=* | ThreadsPerCore=* | RealMemory=*)
      hw="$hw $kv" ;;
    esac
  done
  case $hw in *CPUs=*) ;; *) hw=" CPUs=$(nproc)" ;; esac
  cat >"$dir/slurmdbd.conf" <<EOF || return 1
# written by slurm_cluster.sh (tests/cli) for a private test cluster
AuthType=auth/munge
AuthInfo=socket=$sock/munge.sock
DbdHost=localhost
DbdAddr=127.0.0.1
DbdPort=$dbd_port
SlurmUser=$me
LogFile=$dir/log/slurmdbd.log
PidFile=$sock/slurmdbd.pid
DebugLevel=info
StorageType=accounting_storage/mysql
# localhost + MYSQL_UNIX_PORT in slurmdbd's environment = our unix socket
StorageHost=localhost
StorageUser=$me
StorageLoc=slurm_acct_db
EOF
  # slurmdbd refuses a slurmdbd.conf others can read (it may hold passwords).
  chmod 600 "$dir/slurmdbd.conf" || return 1
  cat >"$dir/slurm.conf" <<EOF || return 1
# written by slurm_cluster.sh (tests/cli) for a private test cluster
ClusterName=$cluster
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$me
SlurmdUser=$me
AuthType=auth/munge
AuthInfo=socket=$sock/munge.sock
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$sock/slurmctld.pid
SlurmdPidFile=$sock/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
MailProg=/bin/true
MpiDefault=none
# cgroups are often read-only or half-mounted in containers
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
# a node that was down comes back by itself
ReturnToService=2
# seconds between SIGTERM and SIGKILL for cancelled jobs (default 30)
KillWait=5
# memory requests count: jobs asking more than is free wait
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# without this a job that asks no memory gets the whole node
DefMemPerCPU=256
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=$dbd_port
AccountingStoragePass=$sock/munge.sock
# like a real site: jobs need a valid account
AccountingStorageEnforce=associations
# sample every second so sacct's MaxRSS sees short jobs
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=1
JobAcctGatherParams=OverMemoryKill
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host$hw State=UNKNOWN
PartitionName=$partition Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

  # Clients started from here on, and the caller, use the private cluster.
  export SLURM_CONF=$dir/slurm.conf

  # --- slurmdbd (finds slurmdbd.conf next to SLURM_CONF).
  _sc_spawn "$dir" slurmdbd slurmdbd env MYSQL_UNIX_PORT="$sock/mysql.sock" \
    SLURM_CONF="$dir/slurm.conf" "$(_sc_which slurmdbd)" -D
  _sc_wait "$dir" slurmdbd "slurmdbd on port $dbd_port" "$dir/log/slurmdbd.log" -- \
    timeout 10 sacctmgr -n list cluster || return 1

  # --- accounting: cluster, account and users must exist before slurmctld
  # starts, or it registers without them and refuses jobs (enforce=associations).
  local out u
  local -a users=(root)
  [ "$me" = root ] || users+=("$me")
  if ! out=$({ timeout 20 sacctmgr -i add cluster "$cluster" &&
               timeout 20 sacctmgr -i add account "$account" Cluster="$cluster" \
                 Description="fovea tests" Organization=fovea &&
               for u in "${users[@]}"; do
                 timeout 20 sacctmgr -i add user "$u" Account="$account" Cluster="$cluster" || exit 1
                 timeout 20 sacctmgr -i modify user where name="$u" set DefaultAccount="$account" || exit 1
               done; } 2>&1); then
    _sc_say "registering cluster $cluster in accounting failed; see $dir/log/slurmdbd.log"
    printf '%s\n' "$out" | sed 's/^/  /' >&2
    return 1
  fi

  # --- slurmctld, then slurmd (-N: our node name even if the FQDN differs).
  _sc_spawn "$dir" slurmctld slurmctld "$(_sc_which slurmctld)" -D -f "$dir/slurm.conf"
  _sc_wait "$dir" slurmctld "slurmctld on port $ctld_port" "$dir/log/slurmctld.log" -- \
    timeout 10 scontrol ping || return 1
  _sc_spawn "$dir" slurmd slurmd "$(_sc_which slurmd)" -D -f "$dir/slurm.conf" -N "$host"
  if ! _sc_wait "$dir" slurmd "node $host to be idle" "$dir/log/slurmd.log" -- \
         _sc_node_idle "$host"; then
    # why slurmctld does not use the node (e.g. "Low RealMemory")
    timeout 10 scontrol show node "$host" 2>&1 | grep -E 'State=|Reason=' | sed 's/^ */  /' >&2
    return 1
  fi
  _sc_wait "$dir" slurmdbd "sacct to answer" "$dir/log/slurmdbd.log" -- \
    timeout 10 sacct -n -a -X || return 1
  return 0
}

# Stop the cluster started by slurm_cluster_start (or the one in DIR):
# cancel its jobs, stop the daemons newest first, kill job steps left over,
# and delete the database and state (logs and configuration stay in DIR for
# post-mortems unless the caller deletes DIR).  Idempotent, never fails, so
# it can be the EXIT trap.
slurm_cluster_stop() {
  local dir=${1:-${_SC_DIR:-}} pid comm name i jobs sockdir="" daemons=""
  [ -n "$dir" ] && [ -d "$dir" ] || return 0
  # The same spelling as at start, for the SLURM_CONF=DIR/... comparisons.
  dir=$(cd "$dir" && pwd -P) || return 0
  for name in $_SC_DAEMONS; do daemons="$name $daemons"; done

  # Running jobs first, while slurmctld and slurmd can still end them cleanly
  # (a killed slurmd leaves its slurmstepd and the job's processes behind).
  read -r pid comm <<<"$(_sc_pid_of "$dir" slurmctld)"
  if _sc_alive "$pid" "$comm" && [ -r "$dir/slurm.conf" ]; then
    jobs=$(SLURM_CONF=$dir/slurm.conf timeout 10 squeue -h -o %A 2>/dev/null | tr '\n' ' ') || jobs=""
    if [ -n "${jobs// /}" ]; then
      # shellcheck disable=SC2086  # one argument per job id
      SLURM_CONF=$dir/slurm.conf timeout 10 scancel $jobs >/dev/null 2>&1 || true
      for ((i = 0; i < 100; i++)); do
        [ -z "$(_sc_stepds "$dir")" ] && break
        sleep 0.1
      done
    fi
  fi

  for name in $daemons; do _sc_kill "$dir" "$name"; done

  # Job steps that outlived slurmd: kill them with all their processes.
  for pid in $(_sc_stepds "$dir"); do
    # shellcheck disable=SC2046  # one argument per PID
    kill -KILL $(_sc_tree "$pid") 2>/dev/null || true
  done

  [ -r "$dir/sockdir" ] && read -r sockdir <"$dir/sockdir"
  case $sockdir in /tmp/slurmc.*) rm -rf "$sockdir" ;; esac
  rm -rf "${dir:?}/run" "$dir/sockdir"
  if [ "${FOVEA_SLURM_KEEP:-0}" != 1 ]; then
    rm -rf "${dir:?}/mysql" "$dir/state" "$dir/spool" "$dir/munge"
  fi
  # A SLURM_CONF pointing at a stopped cluster would only make clients hang.
  [ "${SLURM_CONF:-}" = "$dir/slurm.conf" ] && unset SLURM_CONF
  _sc_path_remove "$dir/bin"
  rm -rf "${dir:?}/bin"
  [ "$dir" = "${_SC_DIR:-}" ] && _SC_DIR=""
  return 0
}
