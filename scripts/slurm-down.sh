#!/usr/bin/env bash
# Stop exactly the daemons scripts/slurm-up.sh started (by the pid files in
# $SLURM_TEST_DIR, default /tmp/spurgear-slurm) and remove their pid files,
# stale ones included. Safe to run when nothing is up.
set -uo pipefail
D="${SLURM_TEST_DIR:-/tmp/spurgear-slurm}"
for name in slurmd slurmctld munged; do
  f="$D/$name.pid"
  [ -f "$f" ] || continue
  pid="$(cat "$f" 2>/dev/null || true)"
  if [[ "$pid" =~ ^[0-9]+$ ]] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ]; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null
    echo "slurm-down: stopped $name ($pid)"
  fi
  rm -f "$f"
done
# munged's own pid file, when it named the munged stopped above
[ -f /run/munge/munged.pid ] && ! kill -0 "$(cat /run/munge/munged.pid 2>/dev/null)" 2>/dev/null \
  && rm -f /run/munge/munged.pid
exit 0
