#!/usr/bin/env bash
# A process that dies mid-run: amb-run reports which one and exits non-zero, and the log written up
# to that point can still be read (by h5py, without our code).
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_death.XXXXXX)
trap 'kill $RUN 2>/dev/null || true; rm -rf "$OUT"' EXIT
"$BIN/amb-run" "$CFG/beam_kill.toml" --out "$OUT/kill" > "$OUT/run.log" 2>&1 &
RUN=$!
# Wait until the run has started and the monitor has flushed a second of samples.
for _ in $(seq 1 600); do
  grep -q "starting beam_kill" "$OUT/run.log" 2>/dev/null && break
  sleep 0.1
done
grep -q "starting beam_kill" "$OUT/run.log" || { cat "$OUT/run.log"; fail "run did not start"; }
sleep 3
PID=$(grep -o "started amb-shore (pid [0-9]*" "$OUT/run.log" | grep -o "[0-9]*$")
[ -n "$PID" ] || fail "no amb-shore pid"
kill -KILL "$PID"
set +e; wait $RUN; rc=$?; set -e
[ $rc -ne 0 ] || fail "amb-run exited 0 after amb-shore was killed"
grep -q "amb-shore failed (killed by signal" "$OUT/run.log" || { cat "$OUT/run.log"; fail "amb-run did not name amb-shore"; }
$PY - "$OUT/kill/log.h5" <<'PYEOF' || fail "log not readable after the crash"
import sys, h5py
f = h5py.File(sys.argv[1], "r")
n = len(f["truth"])
print("truth records readable after the crash:", n)
assert n > 1000, n
PYEOF
echo "process death reported and log readable"
exit 0
