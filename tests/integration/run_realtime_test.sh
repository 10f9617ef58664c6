#!/usr/bin/env bash
# amb-run, realtime: the beam is paced on CLOCK_MONOTONIC through the link; the run completes, the
# reliable truth log is complete, the beam stays levitated and the measured delay is near the configured.
# Whether this host (under the test suite's load) sustains 2 kHz is not something a test can promise; that
# a realtime run never passes silently when it does not is: summary.json's realtime verdict, its reasons
# and amb-run's exit status (0 sustained, 3 not) must agree.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_realtime.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
printf '[run]\nhost_check_s = 0.5\n' >"$OUT/host_check.toml"  # the host probed first, at the rig's 2 kHz
"$BIN/amb-run" "$CFG/beam_short_realtime.toml" --overlay "$OUT/host_check.toml" --out "$OUT/rt" > "$OUT/run.log" 2>&1
RC=$?
[ "$RC" = 0 ] || [ "$RC" = 3 ] || { cat "$OUT/run.log"; cat "$OUT"/rt/*.log; fail "amb-run exited $RC"; }
S=$OUT/rt/summary.json
SUSTAINED=$(json_get "$S" "['realtime']['sustained']")
if [ "$RC" = 0 ]; then
  [ "$(json_get "$S" "['ok']")" = True ] || fail "exit 0 but summary ok is not true"
  [ "$SUSTAINED" = True ] || fail "exit 0 but the realtime verdict is $SUSTAINED"
else
  [ "$(json_get "$S" "['ok']")" = False ] || fail "exit 3 but summary ok is true"
  [ "$SUSTAINED" = False ] || fail "exit 3 but the realtime verdict is $SUSTAINED"
  grep -q "realtime not sustained" "$OUT/run.log" || fail "amb-run did not say why the run is not ok"
  echo "this host did not sustain 2 kHz under the suite's load: $(json_get "$S" "['realtime']['reasons']")"
fi
$PY - "$S" <<'PYEOF' || fail "realtime section inconsistent"
import json, sys
r = json.load(open(sys.argv[1]))["realtime"]
on = r["on_time"]
assert on["on_time_steps"] + on["missing_steps"] == on["steps"], on
assert r["rig"]["on_time_steps"] == on["on_time_steps"], (r["rig"], on)   # the rig's count and the log's agree
assert r["processes"]["rig"]["iterations"] == r["steps"], r["processes"]["rig"]
assert r["loop_steps"] == r["cable_loop_steps"] + r["jitter_budget_steps"], r
print("on time", on["fraction"], "needed budget", r["needed_jitter_budget_steps"], "of", r["jitter_budget_steps"])
PYEOF
$PY - "$S" "$OUT/rt/host_check.json" "$OUT/rt/report.md" <<'PYEOF' || fail "host check missing or inconsistent"
import json, os, sys
h, f = json.load(open(sys.argv[1]))["host_check"], json.load(open(sys.argv[2]))
h_file = dict(h); h_file.pop("rig_cpus_behind_schedule_fraction")
assert h_file == f, "summary.json's host_check is not host_check.json"
assert h["rig_cpus_behind_schedule_fraction"] == max(c["behind_schedule_fraction"] for c in h["cpus"]), h
assert h["rate_hz"] == 2000 and h["seconds"] == 0.5, h
assert len(h["cpus"]) == os.cpu_count(), h["cpus"]
for c in h["cpus"]:
    # 0.5 s at 2 kHz: 1000 deadlines, fewer wake-ups where a stall made the schedule slip past some
    assert 0 < c["wakes"] <= 1001 and c["wakes"] + 20 * c["behind_schedule"] >= 1000, c
    assert 0 < c["wake_p50_s"] <= c["wake_p99_s"] <= c["wake_max_s"], c
    assert c["behind_schedule"] <= c["wakes"], c
assert h["needed_jitter_budget_steps"] >= 1 and h["preemption"], h
assert "## Host check" in open(sys.argv[3]).read()
print("host check: preemption", h["preemption"], "worst behind", h["worst_behind_schedule_fraction"],
      "budget", h["needed_jitter_budget_steps"])
PYEOF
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
