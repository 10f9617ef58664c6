#!/usr/bin/env bash
# amb-run, realtime: the beam is paced on CLOCK_MONOTONIC through the link; the run completes, the
# reliable truth log is complete, the beam stays levitated and the measured delay is near the configured.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_realtime.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
rc=0
"$BIN/amb-run" "$CFG/beam_short_realtime.toml" --out "$OUT/rt" > "$OUT/run.log" 2>&1 || rc=$?
S=$OUT/rt/summary.json
[ -f "$S" ] || { cat "$OUT/run.log"; fail "amb-run (exit $rc) wrote no summary.json"; }
# Whether this shared host sustained the sample rate is the run's verdict, not this test's: a run whose
# only fault is the timing must say so (ok false, exit 1, the reason in not_ok_reasons and in the monitor's
# last line); anything else must be ok.
$PY - "$S" "$rc" <<'PYEOF' || { cat "$OUT/run.log"; cat "$OUT"/rt/*.log; fail "summary ok / realtime verdict"; }
import json, sys
s = json.load(open(sys.argv[1])); rc = int(sys.argv[2]); r = s["realtime"]
print("ok", s["ok"], "sustained", r["sustained"], "reasons", s["not_ok_reasons"])
assert r["sustained"] is not None and r["processes"]["rig"] is not None, r
if r["sustained"]:
    assert s["ok"] is True and rc == 0, (s["ok"], rc)
else:
    assert s["ok"] is False and rc == 1, (s["ok"], rc)
    assert r["reasons"], r
    assert all(x.startswith("realtime not sustained") for x in s["not_ok_reasons"]), s["not_ok_reasons"]
PYEOF
if [ "$rc" != 0 ]; then
  grep -q "NOT ok: realtime not sustained" "$OUT"/rt/amb-monitor.log || fail "the monitor's last line does not say why"
  echo "note: this host did not sustain the sample rate: $(json_get "$S" "['realtime']['reasons']")"
fi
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
