#!/usr/bin/env bash
# Issue 18 on a real Slurm: a 12 x 40 design map (configs/design_map_mu.toml
# scaled down) submitted as a 3-task job array plus its merge job through
# `spurgear slurm --submit` gives the cells, boundary and curves CSVs and the
# SVG of an unsharded run byte for byte; then the same with one array task
# killed mid-run by `scontrol requeue` (it resumes from its checkpoints).
# Starts a single-node Slurm with scripts/slurm-up.sh (stop it with
# scripts/slurm-down.sh); when Slurm cannot run here it prints SKIP, exits 0.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
bin="${SPURGEAR:-$root/target/debug/spurgear}"
[ -x "$bin" ] || cargo build -p validate --bin spurgear --locked
rc=0
bash scripts/slurm-up.sh || rc=$?
if [ "$rc" = 77 ]; then
  echo "SKIP slurm-test: Slurm cannot run on this machine (see the reason above); the Slurm test did NOT run" >&2
  exit 0
elif [ "$rc" != 0 ]; then
  echo "slurm-test: slurm-up.sh failed with $rc" >&2
  exit "$rc"
fi
export SLURM_CONF="${SLURM_TEST_DIR:-/tmp/spurgear-slurm}/slurm.conf"
work="$(mktemp -d /tmp/spurgear-slurm-test.XXXXXX)"
sed -e 's/^rows = .*/rows = 12/' -e 's/^columns = .*/columns = 40/' configs/design_map_mu.toml >"$work/map12x40.toml"
files=(design_map_mu_cells.csv design_map_mu_boundary.csv design_map_mu_curves.csv design_map_mu.svg)
now() { date +%s.%N; }
secs() { awk "BEGIN { printf \"%.2f\", $2 - $1 }"; }

t0=$(now)
"$bin" run "$work/map12x40.toml" --out "$work/whole" --quiet 2>/dev/null
t1=$(now)
echo "slurm-test: unsharded run (12 x 40, $(nproc) cores): $(secs "$t0" "$t1") s"

# wait until both jobs have left the queue; fail on a never-satisfied dependency or a timeout
wait_jobs() {
  local ids="$1" deadline=$(($(date +%s) + ${SLURM_TEST_TIMEOUT:-900}))
  while :; do
    local q
    q="$(squeue -h -j "$ids" -o '%i %T %r' 2>/dev/null || true)"
    [ -z "$q" ] && return 0
    if grep -q DependencyNeverSatisfied <<<"$q"; then
      echo "slurm-test: FAIL, an array task failed (the merge can never run):" >&2
      echo "$q" >&2
      return 1
    fi
    if [ "$(date +%s)" -gt "$deadline" ]; then
      echo "slurm-test: FAIL, jobs still queued after the timeout:" >&2
      echo "$q" >&2
      return 1
    fi
    sleep 0.2
  done
}

# submit into $1; with $2 = requeue, requeue array task 2 once it has written a checkpoint row
submit_and_check() {
  local out="$1" mode="${2:-}" sub array merge
  local t0 t1
  t0=$(now)
  sub="$("$bin" slurm "$work/map12x40.toml" --shards 3 --out "$out" --time 00:30:00 --submit 2>/dev/null)"
  echo "$sub" | sed 's/^/slurm-test:   /'
  array="$(awk '/^array job/ {print $3}' <<<"$sub")"
  merge="$(awk '/^merge job/ {print $3}' <<<"$sub")"
  if [ "$mode" = requeue ]; then
    local ck="$out/.checkpoint/design_map_mu.shard2of3" deadline=$(($(date +%s) + 300))
    until [ -n "$(find "$ck" -name '*.json' ! -name key.json 2>/dev/null | head -n1)" ]; do
      if [ "$(date +%s)" -gt "$deadline" ] || [ -f "$out/design_map_mu_cells.shard2of3.csv" ]; then break; fi
      sleep 0.05
    done
    if [ -f "$out/design_map_mu_cells.shard2of3.csv" ]; then
      echo "slurm-test: NOTE task 2 finished before it could be requeued (the requeue part did not exercise a resume)" >&2
    else
      scontrol requeue "${array}_2"
      # a requeued job is held back for a while before it is eligible again; let it start now
      scontrol update JobId="${array}_2" StartTime=now 2>/dev/null || true
      echo "slurm-test:   requeued task ${array}_2 mid-run"
    fi
  fi
  wait_jobs "$array,$merge"
  t1=$(now)
  local state
  state="$(scontrol show job "$merge" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n1 || true)"
  if [ "$state" != "JobState=COMPLETED" ]; then
    echo "slurm-test: FAIL, merge job $merge ended with '${state:-unknown}'" >&2
    cat "$out"/slurm-*.out >&2 || true
    return 1
  fi
  local f bad=0
  for f in "${files[@]}"; do
    if ! cmp "$work/whole/$f" "$out/$f"; then
      echo "slurm-test: FAIL, $f differs from the unsharded run" >&2
      bad=1
    fi
  done
  [ "$bad" = 0 ] || return 1
  echo "slurm-test: Slurm 3-task array + merge: $(secs "$t0" "$t1") s, ${#files[@]} files identical to the unsharded run"
  grep -h "rows from the checkpoint" "$out"/report.shard*.md | sed 's/^/slurm-test:   resumed: /' || true
}

submit_and_check "$work/array"
if [ "${SLURM_TEST_REQUEUE:-1}" = 1 ]; then
  echo "slurm-test: again, with task 2 requeued mid-run"
  submit_and_check "$work/requeue" requeue
fi
rm -rf "$work"
echo "slurm-test: PASS"
