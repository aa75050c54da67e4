#!/usr/bin/env bash
# Stops the cluster that scripts/slurm/up.sh started in DIR: slurmd, slurmctld and munged, each by
# its pid file (all are signalled first, then each is waited for, up to 10 s). Leaves DIR (logs,
# state) in place.
set -euo pipefail

dir="${1:?usage: scripts/slurm/down.sh DIR}"
pids=()
for pid_file in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [ -s "$pid_file" ] || continue
    pid="$(cat "$pid_file")"
    if kill "$pid" 2>/dev/null; then
        pids+=("$pid")
    fi
    rm -f "$pid_file"
done
status=0
for pid in "${pids[@]}"; do
    for _ in $(seq 200); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.05
    done
    if kill -0 "$pid" 2>/dev/null; then
        echo "scripts/slurm/down.sh: process $pid still runs after 10 s" >&2
        status=1
    fi
done
exit "$status"
