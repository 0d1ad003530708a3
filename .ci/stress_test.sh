#!/usr/bin/env bash
# Runs a command several times in a row beside CPU-bound processes, printing each run's wall
# time: a hunt for tests that pass only on an idle machine (`make stress-test`).
#
# Usage: .ci/stress_test.sh [--runs N] [--loads K] -- COMMAND [ARG...]
#   --runs N   run COMMAND N times in a row (default 3)
#   --loads K  beside K busy-looping processes (default 2), started first and always stopped
#              on exit (normal end, failure, Ctrl-C or SIGTERM)
# Exits 0 if every run exited 0, else 1 (130/143 when interrupted).
set -u
set -m  # Every background job in its own process group: a stop reaches all of its processes.

runs=3
loads=2
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --loads) loads="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "stress_test.sh: unknown option $1 (usage: [--runs N] [--loads K] -- COMMAND)" >&2
       exit 2 ;;
  esac
done
if [[ $# -eq 0 ]] || ! [[ "$runs" =~ ^[1-9][0-9]*$ && "$loads" =~ ^[0-9]+$ ]]; then
  echo "stress_test.sh: usage: [--runs N >= 1] [--loads K >= 0] -- COMMAND [ARG...]" >&2
  exit 2
fi

groups=()  # Process groups to stop on exit: the loads and the running command.
stop_all() {
  for group in "${groups[@]}"; do
    kill -TERM -- "-$group" 2>/dev/null
  done
  for group in "${groups[@]}"; do
    wait "$group" 2>/dev/null
  done
}
trap stop_all EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

for ((k = 1; k <= loads; k++)); do
  (while :; do :; done) &
  groups+=("$!")
done
load_pids=("${groups[@]}")
echo "stress_test: $loads CPU-bound processes (pids ${load_pids[*]:-none}) beside $runs runs of: $*"

failed=0
for ((i = 1; i <= runs; i++)); do
  for pid in "${load_pids[@]}"; do
    kill -0 "$pid" 2>/dev/null || { echo "stress_test: load process $pid died" >&2; exit 1; }
  done
  start=$EPOCHREALTIME
  "$@" &
  command_pid=$!
  groups+=("$command_pid")
  wait "$command_pid"
  status=$?
  unset 'groups[-1]'
  wall=$(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }')
  echo "stress_test: run $i/$runs: wall time $wall s, exit $status"
  [[ $status -eq 0 ]] || failed=1
done
exit "$failed"
