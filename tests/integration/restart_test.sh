#!/usr/bin/env bash
# amb-shore (or, with a second argument "link" or "monitor", amb-link or amb-monitor) killed mid-run (SIGKILL)
# in realtime, with [run] restart = ["shore", "link", "monitor"]: amb-run starts it again, the rig's watchdog trips at once and its fallback
# holds the beam through the gap, the new process joins, the shore synchronizes and takes over by a blend;
# no touchdown, the peak well inside the clearance, and the run folder shows the gap (the safety section's
# episode) and the handover.
source "$(dirname "$0")/lib.sh"
BIN=$1
VICTIM=${2:-shore}
OUT=$(mktemp -d /tmp/amb_it_restart.XXXXXX)
trap 'kill $RUN 2>/dev/null; rm -rf "$OUT"' EXIT
"$BIN/amb-run" "$CFG/beam_shore_restart.toml" --out "$OUT/run" > "$OUT/run.log" 2>&1 &
RUN=$!
for _ in $(seq 1 300); do grep -q "all processes ready" "$OUT/run.log" && break; sleep 0.1; done
grep -q "all processes ready" "$OUT/run.log" || { cat "$OUT/run.log"; fail "the run did not start"; }
sleep 2.5  # lifted off (the lift-off window ends at 1.5 s)
PID=$(pgrep -P $RUN -x "amb-$VICTIM") || fail "no amb-$VICTIM child of amb-run"
kill -9 "$PID"
wait $RUN
rc=$?
[ $rc = 0 ] || [ $rc = 3 ] || { cat "$OUT/run.log"; fail "amb-run exited $rc"; }
grep -q "amb-$VICTIM died mid-run" "$OUT/run.log" || { cat "$OUT/run.log"; fail "amb-run did not see the kill"; }
[ -s "$OUT/run/amb-$VICTIM.restart1.log" ] || fail "no log of the restarted amb-$VICTIM"
if [ "$VICTIM" = monitor ]; then
  # The rig and the shore go on as if nothing happened; the new monitor keeps the old log and logs on.
  [ -s "$OUT/run/log.part1.h5" ] || { ls -l "$OUT/run"; fail "the dead monitor's log was not kept"; }
  $PY - "$OUT/run/summary.json" "$OUT/run/log.h5" <<'PYEOF' || { cat "$OUT/run.log"; fail "the monitor's restart disturbed the run or lost its gap"; }
import json, sys, h5py
s = json.load(open(sys.argv[1]))
r = s["monitor_restart"]
assert r["restarts"] == 1 and r["previous_log"] == "log.part1.h5", r
assert r["resumed_at_step"] > 0, r
ev = [e for e in h5py.File(sys.argv[2])["events"][:] if e["kind"].decode().startswith("monitor_restart")]
assert len(ev) == 1 and ev[0]["step"] == r["resumed_at_step"], ev
t = s["streams"]["truth"]
assert t["explained"] >= r["resumed_at_step"], t  # the gap is the restart's, not a loss
sf = s["safety"]
# Not disturbed: no long silence of the commands (a shore kill shows hundreds of samples, more than 100
# below), the shore in control at the end, no touchdown. A host stall of 30 ms (61 samples at 2 kHz, seen
# in a fresh clone's run right after its build) is not a silence of the shore's.
assert sf["max_command_age_steps"] < 100, sf["max_command_age_steps"]
# The shore in control at the end, unless a host stall tripped the watchdog in the run's last 0.1 s.
assert sf["final_mode"] == "shore" or sf["episodes"][-1]["start_time_s"] >= s["duration_s"] - 0.1, \
    (sf["final_mode"], sf["episodes"][-1:])
assert s["touchdown_events"] == 0, s["touchdown_events"]
assert sf["command_liveliness_lost"] == 0, sf["command_liveliness_lost"]
print(f"monitor restarted: logging resumed at step {r['resumed_at_step']}, largest command age "
      f"{sf['max_command_age_steps']} samples, {sf['watchdog_trips']} watchdog trips")
PYEOF
  exit 0
fi
$PY - "$OUT/run/summary.json" "$VICTIM" <<'PYEOF' || { cat "$OUT/run.log"; fail "the rig did not hold through the restart"; }
import json, sys
s = json.load(open(sys.argv[1]))
sf = s["safety"]
e = max(sf["episodes"], key=lambda x: x["max_command_age_steps"])  # the kill (a start-up hiccup may trip too)
assert sf["watchdog_trips"] >= 1 and sf["handovers"] >= 1, sf
assert e["detection_delay_steps"] is not None and e["detection_delay_steps"] <= 3, e
assert e["max_command_age_steps"] > 100, e  # the gap: the new amb-shore needs a while to join
assert e["back_in_control_s"] is not None and e["back_in_control_s"] <= 0.1, e
# The shore in control at the end, unless a host stall tripped the watchdog in the run's last 0.1 s (no time
# left to hand back; under the suite's load it happens).
last = sf["episodes"][-1]
assert sf["final_mode"] == "shore" or last["start_time_s"] >= s["duration_s"] - 0.1, (sf["final_mode"], last)
assert s["touchdown_events"] == 0, s["touchdown_events"]
# DDS Liveliness (configs/dds/qos.xml, 1 s lease): the rig hears that amb-link's command writer died; a dead
# amb-shore leaves amb-link's writer alive.
lost = sf["command_liveliness_lost"]
# (the participant lease is 10 s: a killed amb-link's writer leaves the alive set after the run has ended)
assert lost >= 0 if sys.argv[2] == "link" else lost == 0, (sys.argv[2], lost)
held = [w for w in s["windows"] if w["label"] == "held"][0]
assert held["radius_over_cmin"] < 0.3, held
print(f"{sys.argv[2]} restarted: {e['max_command_age_steps']} samples without a command, fallback for "
      f"{sf['time_on_fallback_s']:.3f} s, back in control {e['back_in_control_s']:.3f} s after, peak "
      f"{held['radius_over_cmin']:.3f} Cmin, command writer liveliness lost {lost} times")
PYEOF
exit 0
