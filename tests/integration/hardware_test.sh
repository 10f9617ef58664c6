#!/usr/bin/env bash
# [hardware] kind = "udp_io" end to end: amb-run starts amb-io-sim (the board emulator, its own process)
# beside amb-rig, amb-link, amb-shore and amb-monitor; the beam in realtime through the board, the link and
# the shore.
#   clean:   levitated (summary ok and stable, or exit 3 when this host did not sustain 2 kHz, as
#            run_realtime_test.sh allows, or a safe landing after a host stall of the exchange long enough
#            to leave the degraded-link window's allowance of samples without a frame), judged from the
#            sensors (no plant truth on hardware);
#   faults:  amb-io-sim loses, delays, duplicates and corrupts 1 % of its sensor frames each: the rig counts
#            each as what it is (CRC failures exactly; every sample without its frame explained by a lost,
#            corrupted or late answer, up to the last few on their way), the beam stays levitated;
#   degraded: from 1.2 s on amb-io-sim loses 40 % of its sensor frames (never fault_after_bad_frames in a
#            row): the link is degraded (hardware.land_after_bad_fraction of land_window_s), the rig lands
#            the beam on its fallback with the frames that still come (landing reason "hardware"), and the
#            run is not ok (an early landing);
#   silent:  the board stops answering at 1 s: the rig's fault after fault_after_bad_frames samples, outputs
#            zeroed and the run stopped (amb-run exit 1), the board's outputs at zero too;
#   sigterm: amb-rig gets SIGTERM mid-run: the run stops, and its last frame zeroes the board's outputs;
#   stall:   amb-io-sim stopped (SIGSTOP) for 30 ms at 1 s, as a host stall would: 60 samples without their
#            frame, the rig lands the beam on its fallback (landing reason "hardware"), and the board's
#            longest gap between command frames says it was the host (the case clean accepts so);
#   absent:  no board at the address: amb-rig exits 2 naming hardware.board before anything moves;
#   comedi:  the same experiment on a DAQ card that is not there (kind = "comedi", a device path that does not
#            exist): amb-rig exits 2 naming hardware.device, through comedilib itself, before anything moves.
# Usage: hardware_test.sh BIN_DIR [clean|faults|degraded|silent|sigterm|stall|absent|comedi]
source "$(dirname "$0")/lib.sh"
BIN=$1
CASE=${2:-clean}
OUT=$(mktemp -d /tmp/amb_it_hardware.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
PORT=$((40000 + $$ % 20000))  # a port of this run: other worktrees run the same test on this host
sed -e "s#^board = .*#board = \"127.0.0.1:$PORT\"#" \
    -e "s#^rig_file = .*#rig_file = \"$ROOT/configs/rigs/beam.toml\"#" "$CFG/beam_hil_short.toml" >"$OUT/hil.toml"
OVERLAY=()
if [ "$CASE" = comedi ]; then
  # One table changed: the board becomes a card.
  $PY - "$OUT/hil.toml" "$OUT/comedi.toml" <<'PYEOF'
import re, sys
text = open(sys.argv[1]).read()
card = ('[hardware]\nkind = "comedi"\ndevice = "/dev/comedi_amb_absent"\nanalog_input_subdevice = 0\n'
        'analog_output_subdevice = 1\ndigital_subdevice = 2\namplifier_enable_channel = 0\n'
        '[hardware.sensors]\nTHETA = 0\n[hardware.commands]\nTHETA = 0\n\n')
text = re.sub(r"^\[hardware\].*?(?=^\[\[windows\]\])", card, text, flags=re.S | re.M)
open(sys.argv[2], "w").write(text)
PYEOF
  "$BIN/amb-rig" --config "$OUT/comedi.toml" >"$OUT/rig.log" 2>&1
  RC=$?
  [ "$RC" = 2 ] || { cat "$OUT/rig.log"; fail "amb-rig exited $RC on a missing card (expected 2)"; }
  grep -q 'hardware.device = "/dev/comedi_amb_absent": cannot open' "$OUT/rig.log" || { cat "$OUT/rig.log"; fail "the error does not name hardware.device"; }
  echo "hardware comedi: amb-rig exit 2 naming hardware.device: $(grep -o 'hardware.device.*' "$OUT/rig.log" | head -1)"
  exit 0
fi
case "$CASE" in
  clean | sigterm | stall) ;;
  faults)
    printf '[hardware.io_sim]\nlost_fraction = 0.01\nlate_fraction = 0.01\nlate_s = 0.002\nduplicated_fraction = 0.01\ncorrupted_fraction = 0.01\nseed = 5\n' >"$OUT/faults.toml"
    OVERLAY=(--overlay "$OUT/faults.toml") ;;
  degraded)
    printf '[hardware.io_sim]\nlost_fraction = 0.4\nfaults_from_s = 1.2\nseed = 5\n' >"$OUT/degraded.toml"
    OVERLAY=(--overlay "$OUT/degraded.toml") ;;
  silent)
    printf '[hardware.io_sim]\nsilent_after_s = 1.0\n' >"$OUT/silent.toml"
    OVERLAY=(--overlay "$OUT/silent.toml") ;;
  absent)
    printf '[hardware]\nconnect_timeout_s = 1.0\n[hardware.io_sim]\nstart = false\n' >"$OUT/absent.toml"
    OVERLAY=(--overlay "$OUT/absent.toml") ;;
  *) fail "unknown case $CASE" ;;
esac
ONLY=()
[ "$CASE" = absent ] && ONLY=(--only rig)  # the rig alone: it fails before it would meet the others
"$BIN/amb-run" "$OUT/hil.toml" "${OVERLAY[@]}" "${ONLY[@]}" --out "$OUT/run" >"$OUT/run.log" 2>&1 &
RUN_PID=$!
RUN=$OUT/run
# One second into the run, the pid amb-run logged for process $1 (the run stopped and the test failed
# without one).
pid_one_second_in() {
  for _ in $(seq 1 300); do grep -q "all processes ready" "$OUT/run.log" && break; sleep 0.1; done
  sleep 1
  local pid
  pid=$(sed -n "s/.*started $1 (pid \([0-9]*\)).*/\1/p" "$OUT/run.log")
  [ -n "$pid" ] || { kill "$RUN_PID"; wait "$RUN_PID"; cat "$OUT/run.log" >&2; fail "no $1 pid in amb-run's log"; }
  echo "$pid"
}
if [ "$CASE" = sigterm ]; then
  RIG_PID=$(pid_one_second_in amb-rig) || exit 1
  kill -TERM "$RIG_PID"   # amb-rig alone
fi
if [ "$CASE" = stall ]; then
  SIM_PID=$(pid_one_second_in amb-io-sim) || exit 1
  kill -STOP "$SIM_PID"   # 30 ms, as a host stall would
  sleep 0.03
  kill -CONT "$SIM_PID"
fi
wait "$RUN_PID"
RC=$?
show() { cat "$OUT/run.log"; for f in "$RUN"/*.log; do echo "----- $f"; tail -n 20 "$f"; done; }
# The rig's and the board's counts, as JSON, for the checks below.
health() { sed -n 's/.*amb-rig: hardware health //p' "$RUN/amb-rig.log" | tail -n 1; }

if [ "$CASE" = absent ]; then
  [ "$RC" = 1 ] || { show; fail "amb-run exited $RC without a board (expected 1)"; }
  grep -q "amb-rig failed (exit status 2)" "$OUT/run.log" || { show; fail "amb-rig did not exit 2"; }
  grep -q "hardware.board = \"127.0.0.1:$PORT\": no answer" "$RUN/amb-rig.log" || { show; fail "the error does not name hardware.board"; }
  echo "hardware absent: amb-rig exit 2 naming hardware.board"
  exit 0
fi
[ -f "$RUN/io_sim.json" ] || { show; fail "amb-io-sim wrote no io_sim.json"; }
H=$(health)
[ -n "$H" ] || { show; fail "amb-rig reported no hardware health"; }
echo "rig: $H"
echo "board: $(tr -d ' \n' <"$RUN/io_sim.json")"

if [ "$CASE" = sigterm ]; then
  [ "$RC" = 1 ] || { show; fail "amb-run exited $RC after amb-rig's SIGTERM (expected 1)"; }
  grep -q "amb-rig: stopped at step" "$RUN/amb-rig.log" || { show; fail "amb-rig did not stop on SIGTERM"; }
  $PY - "$H" "$RUN/io_sim.json" <<'PYEOF' || { show; fail "sigterm: the board's outputs were not zeroed"; }
import json, sys
h, b = json.loads(sys.argv[1]), json.load(open(sys.argv[2]))
assert b["finals"] == 1, b               # the rig's last frame: zero volts, amplifier disabled
assert 1000 < b["steps"] < 4000, b       # stopped mid-run
assert b["watchdog_trips"] == 0, b       # zeroed by the rig, before the board's own watchdog had to
print("stopped after", b["steps"], "board steps; the rig's final frame zeroed the board's outputs")
PYEOF
  echo "hardware sigterm: outputs zeroed, run stopped"
  exit 0
fi
if [ "$CASE" = degraded ]; then
  [ "$RC" = 1 ] || [ "$RC" = 3 ] || { show; fail "amb-run exited $RC on a degraded link (expected 1 or 3: not ok)"; }
  grep -q "amb-rig: landed (hardware)" "$RUN/amb-rig.log" || { show; fail "the rig did not land for the degraded link"; }
  $PY - "$H" "$RUN/io_sim.json" "$RUN/summary.json" <<'PYEOF' || { show; fail "degraded link: not a safe landing"; }
import json, sys
h, b, s = json.loads(sys.argv[1]), json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
assert h["fault"] is False, h            # the board kept answering: a landing, not outputs to zero
assert b["lost"] > 20, b
l = s["landing"]
assert l["reason"] == "hardware" and l["landed"], l
assert 1.2 <= l["start_s"] < 1.5, l      # soon after the losses began
assert s["touchdown_events"] == 0, s["touchdown_events"]   # none before the landing
assert s["ok"] is False and any("landed early" in r for r in s["not_ok_reasons"]), s["not_ok_reasons"]
print("landed from", l["start_s"], "s; the board lost", b["lost"],
      "answers, the rig missed", h["missing"])
PYEOF
  echo "hardware degraded: landed on the fallback"
  exit 0
fi
if [ "$CASE" = silent ]; then
  [ "$RC" = 1 ] || { show; fail "amb-run exited $RC when the board went silent (expected 1)"; }
  grep -q "hardware fault at step .*outputs zeroed, amplifier disabled, run stopped" "$RUN/amb-rig.log" ||
    { show; fail "the rig did not stop on the hardware fault"; }
  $PY - "$H" "$RUN/io_sim.json" <<'PYEOF' || { show; fail "silent board: counts inconsistent"; }
import json, sys
h, b = json.loads(sys.argv[1]), json.load(open(sys.argv[2]))
assert h["fault"] is True, h
assert b["silent"] >= 20, b             # at least the 20 samples that made the fault
assert b["finals"] >= 1, b              # the rig's last frame: outputs to zero, amplifier disabled
assert h["missing"] >= 20, h
print("fault after", h["missing"], "missing frames; the board went silent for", b["silent"], "answers")
PYEOF
  echo "hardware silent: fault, outputs zeroed, run stopped"
  exit 0
fi

# A host stall as long as the degraded-link window's allowance (hardware.land_after_bad_fraction of
# land_window_s: 10 % of 0.1 s, 10 ms) leaves that many samples without their frame, whether it stops the
# rig or the board's emulator, and the rig rightly lands on its fallback (exit 1, "landed early"). That is
# this host not keeping 2 kHz, as exit 3 is: accepted when the board saw such a gap between two command
# frames (io_sim.json's max_command_gap_s, at least 10 ms), and the counts below must still agree.
HOST_STALL=""
if [ "$RC" = 1 ] && grep -q "amb-rig: landed (hardware)" "$RUN/amb-rig.log"; then
  GAP_S=$(json_get "$RUN/io_sim.json" "['max_command_gap_s']")
  if $PY -c "import sys; sys.exit(0 if float('$GAP_S') >= 0.010 else 1)"; then
    HOST_STALL=$GAP_S
    echo "this host stalled the exchange for $GAP_S s (the window's allowance is 10 ms): the rig landed"
  fi
fi
[ "$RC" = 0 ] || [ "$RC" = 3 ] || [ -n "$HOST_STALL" ] || { show; fail "amb-run exited $RC"; }
if [ "$CASE" = stall ]; then
  [ -n "$HOST_STALL" ] || { show; fail "stall: amb-run exited $RC without a landing for the board's 30 ms stall"; }
  $PY -c "import sys; sys.exit(0 if 0.025 <= float('$HOST_STALL') < 1.0 else 1)" ||
    { show; fail "stall: the board's longest gap between command frames is $HOST_STALL s, not the 30 ms it was stopped"; }
fi
S=$RUN/summary.json
[ "$(json_get "$S" "['stable']")" = True ] || { show; fail "beam not stable through udp_io"; }
[ "$(json_get "$S" "['hardware']")" = udp_io ] || fail "summary.json does not name the hardware"
[ "$(json_get "$S" "['plant_truth']")" = False ] || fail "summary.json claims a plant truth on hardware"
[ "$(json_get "$S" "['hardware_counts']['rig']['frames_ok']")" = "$(echo "$H" | $PY -c 'import json,sys; print(json.load(sys.stdin)["frames_ok"])')" ] ||
  fail "summary.json's hardware_counts are not the rig's"
[ "$(json_get "$S" "['hardware_counts']['board']['steps']")" -ge 3999 ] || fail "summary.json has no board counts"
if [ "$RC" = 0 ]; then
  [ "$(json_get "$S" "['ok']")" = True ] || fail "exit 0 but summary ok is not true"
elif [ -n "$HOST_STALL" ]; then
  $PY - "$S" <<'PYEOF' || { show; fail "landed after a host stall, but not for the hardware link alone"; }
import json, sys
s = json.load(open(sys.argv[1]))
l = s["landing"]
assert l["reason"] == "hardware" and l["landed"], l
assert s["touchdown_events"] == 0, s["touchdown_events"]   # none before the landing
print("landed from", l["start_s"], "s after the host's stall")
PYEOF
else
  echo "this host did not sustain 2 kHz under the suite's load: $(json_get "$S" "['realtime']['reasons']")"
fi
$PY - "$H" "$RUN/io_sim.json" "$CASE" <<'PYEOF' || { show; fail "$CASE: the rig's and the board's counts disagree"; }
import json, sys
h, b, case = json.loads(sys.argv[1]), json.load(open(sys.argv[2])), sys.argv[3]
# 2 s at 2 kHz, then the rig's landing (core/safety/rig_supervisor.hpp), whose samples go through the board too.
steps = h["frames_ok"] + h["missing"]
assert h["fault"] is False, h
assert steps >= 4000, h
assert b["steps"] >= steps - 1, b                # every sample stepped on the board
assert b["finals"] >= 1, b                       # the rig's last frame zeroed the board's outputs
assert b["watchdog_trips"] == 0, b
assert h["out_of_sequence"] == 0 and h["malformed"] == 0, h
injected = b["lost"] + b["late"] + b["corrupted"]
# A sample without its frame is a lost or corrupted answer, or one counted late when it came (a late answer
# already there when the rig looks is on time; the host's own late answers count alike); the last few may
# still be on their way at the end.
# A duplicate that comes after the next good frame counts late, not duplicated, and is no missing sample.
dups_late = b["duplicated"] - h["duplicated"]
unexplained = h["missing"] - (b["lost"] + b["corrupted"] + h["late"] - dups_late)
assert 0 <= dups_late, (h, b)
assert 0 <= unexplained <= 4, (h, b)     # at 2 kHz a 2 ms late answer is 4 samples on its way
if case in ("clean", "stall"):
    assert injected + b["duplicated"] == 0, b
    assert h["duplicated"] == 0 and h["crc_failed"] == 0, h
else:
    for k in ("lost", "late", "duplicated", "corrupted"):
        assert b[k] > 10, (k, b)                 # 1 % of 4000
    assert h["crc_failed"] == b["corrupted"], (h, b)   # a corrupted frame fails its CRC whenever it comes
    assert h["duplicated"] >= b["duplicated"] // 2, (h, b)
    assert h["late"] >= b["late"] // 4, (h, b)
print("rig missing", h["missing"], "of which injected", injected, "; exchange p50 %.1f us p99 %.1f us"
      % (1e6 * h["exchange_p50_s"], 1e6 * h["exchange_p99_s"]))
PYEOF
echo "hardware $CASE: ok"
exit 0
