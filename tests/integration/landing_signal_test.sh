#!/usr/bin/env bash
# amb-rig stopped mid-run (SIGTERM) in realtime: it does not drop the beam but lands it (the fallback PID's
# descent to the rail, the amplifiers off) before it exits, and the run folder shows the landing: reason
# "signal", landed, its contacts apart from the experiment's touchdowns, the run not ok (it landed early).
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_landing.XXXXXX)
trap 'kill $RUN 2>/dev/null; rm -rf "$OUT"' EXIT
"$BIN/amb-run" "$CFG/beam_shore_restart.toml" --out "$OUT/run" > "$OUT/run.log" 2>&1 &
RUN=$!
for _ in $(seq 1 300); do grep -q "all processes ready" "$OUT/run.log" && break; sleep 0.1; done
grep -q "all processes ready" "$OUT/run.log" || { cat "$OUT/run.log"; fail "the run did not start"; }
sleep 2.5  # lifted off and held
PID=$(pgrep -P $RUN -x amb-rig) || fail "no amb-rig child of amb-run"
kill -TERM "$PID"
wait $RUN
grep -q "amb-rig: landed (signal)" "$OUT/run/amb-rig.log" || { cat "$OUT/run/amb-rig.log"; fail "amb-rig did not land on SIGTERM"; }
$PY - "$OUT/run/summary.json" <<'PYEOF' || { cat "$OUT/run.log"; fail "the run folder does not show the landing"; }
import json, sys
s = json.load(open(sys.argv[1]))
l = s["landing"]
assert l["reason"] == "signal" and l["landed"] and l["early"], l
assert l["contacts"] >= 1 and l["peak_contact_force"] > 0.0, l
assert s["touchdown_events"] == 0, s["touchdown_events"]  # the landing's contacts are its own
assert not s["ok"] and any("landed early" in r for r in s["not_ok_reasons"]), s["not_ok_reasons"]
print(f"landed on SIGTERM at {l['start_s']:.3f} s in {l['duration_s']:.3f} s, peak contact "
      f"{l['peak_contact_force']:.2f} {l['contact_force_unit']}, {l['contacts']} contacts")
PYEOF
exit 0
