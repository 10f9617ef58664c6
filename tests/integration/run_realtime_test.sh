#!/usr/bin/env bash
# amb-run, realtime: the beam is paced on CLOCK_MONOTONIC through the link; the run completes, the
# reliable truth log is complete, the beam stays levitated and the measured delay is near the configured.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_realtime.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
"$BIN/amb-run" "$CFG/beam_short_realtime.toml" --out "$OUT/rt" > "$OUT/run.log" 2>&1 || { cat "$OUT/run.log"; cat "$OUT"/rt/*.log; fail "amb-run exited non-zero"; }
S=$OUT/rt/summary.json
[ "$(json_get "$S" "['ok']")" = True ] || fail "summary ok is not true"
[ "$(json_get "$S" "['stable']")" = True ] || fail "beam not stable in realtime"
[ "$(json_get "$S" "['mode']")" = realtime ] || fail "mode"
$PY - "$S" <<'PYEOF' || fail "measured delay far from configured"
import json, sys
d = json.load(open(sys.argv[1]))["delay"]
print("configured", d["configured_s"], "measured p50", d["measured_p50_s"])
# Loose sanity bound only: the tight accuracy figure is a benchmark.
assert d["measured_p50_s"] > 0.5 * d["configured_s"], d
assert d["measured_p50_s"] < d["configured_s"] + 2e-3, d
PYEOF
echo "realtime run ok"
exit 0
