#!/usr/bin/env bash
# Profile a running node under the latency benchmark's load with py-spy (bench/requirements.txt).
#
#   sudo -E bash bench/profile_node.sh ik_rate_node     # or jacobian_node, "relay_node.py ik", ...
#
# Starts bench/bench_node_latency.py (DDS confined by scripts/ros_env.sh), waits for the process
# whose command line matches the pattern, samples it for 5 s and prints the hottest frames
# (share of the samples taken while it ran). py-spy needs ptrace rights (root or CAP_SYS_PTRACE).
set -eo pipefail
cd "$(dirname "$0")/.."
PATTERN="${1:-ik_rate_node}"
case "$PATTERN" in
  *relay*|*.py*) ;;
  *) PATTERN="lib/$PATTERN/$PATTERN" ;;
esac
source scripts/ros_env.sh
OUT="$(mktemp -d)"
python bench/bench_node_latency.py --rounds 1 --seconds 12 --sweep > "$OUT/bench.txt" 2>&1 &
BENCH=$!
PID=""
for _ in $(seq 1 300); do PID="$(pgrep -f "$PATTERN" | head -1 || true)"; [ -n "$PID" ] && break; sleep 0.2; done
[ -n "$PID" ] || { echo "no process matching '$PATTERN'"; kill "$BENCH"; exit 1; }
sleep 4
.venv/bin/py-spy record --pid "$PID" --duration 5 --rate 500 --nonblocking --format raw --output "$OUT/profile.raw" >/dev/null 2>&1
wait "$BENCH" || true
python3 - "$OUT/profile.raw" <<'PY'
import collections, sys
total, n_all = collections.Counter(), 0
for line in open(sys.argv[1]):
    stack, _, n = line.rstrip().rpartition(' ')
    n_all += int(n)
    for frame in set(stack.split(';')):
        total[frame] += int(n)
print(f'{n_all} samples at 500 Hz over 5 s (on-CPU share of the process: {n_all / 25:.0f}%)')
for frame, n in total.most_common(20):
    print(f'{100 * n / n_all:5.1f}%  {frame}')
PY
echo "raw profile: $OUT/profile.raw"
