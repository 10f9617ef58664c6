#!/usr/bin/env bash
# DDS Security against a rogue participant (amb-rogue, tests/support/rogue_participant.cpp), on the short
# lockstep beam run (tests/integration/configs/beam_short_lockstep.toml), whose clean result is amb-sim's bit
# for bit. The rogue joins the subsea domain with the run's partition, reads the commands and publishes forged
# ones (one step newer, other voltages), floods blind at 12 kHz and reads the sensor samples.
#
#   off:       no security, twice (forging; flooding). The rogue must succeed (so that the test can fail): it
#              reads sensor samples and commands, and the rig takes its commands; a packet capture holds
#              sensor values in plain text.
#   on:        security on, the rogue without a certificate. The run is ok and bit-identical to amb-sim (the
#              rig took no foreign command: its logged command and truth streams and its counters are those of
#              the clean run), the rogue read nothing, the capture holds no sensor value in plain text.
#   on+ident:  security on, the rogue authenticated as `recorder` (a valid identity whose permissions grant no
#              command publishing): its own command writer is refused (logged), the run is bit-identical.
# The keys are made once (./amb pki); four runs.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_security.XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  [ -n "${AMB_TEST_KEEP:-}" ] && echo "kept $OUT" >&2 || rm -rf "$OUT"
}
trap cleanup EXIT
SHORE=60
SUBSEA=61
"$ROOT/tools/amb_pki.sh" "$OUT/pki" --shore-domain $SHORE --subsea-domain $SUBSEA >/dev/null || fail "amb pki failed"

# The test's experiment with its own domains and partition, secured when $2 is a folder.
config() {
  local name=$1 sec=${2:-}
  sed -e "s|^rig_file = .*|rig_file = \"$ROOT/configs/rigs/beam.toml\"|" \
    -e "s|^shore_domain = .*|shore_domain = $SHORE|" \
    -e "s|^subsea_domain = .*|subsea_domain = $SUBSEA\npartition = \"amb-security-$$-$name\"${sec:+\nsecurity_dir = \"$sec\"}|" \
    "$CFG/beam_short_lockstep.toml" >"$OUT/$name.toml"
}

CAPTURE=1
command -v tcpdump >/dev/null || { echo "tcpdump missing: ./amb setup installs it" >&2; exit 1; }
if ! timeout 2 tcpdump -i lo -c 1 -w /dev/null udp >/dev/null 2>&1 && [ "$(id -u)" -ne 0 ]; then
  echo "SKIP the packet captures: tcpdump cannot capture on lo without root" >&2
  CAPTURE=0
fi

# run NAME [rogue options...]: the rogue, a capture of the loopback's UDP and amb-run of $OUT/NAME.toml.
run() {
  local name=$1
  shift
  local tcpdump_pid=""
  if [ "$CAPTURE" = 1 ]; then
    # Only this test's domains (RTPS ports 7400 + 250 d + ...): other runs on this host send the same values.
    tcpdump -i lo -U -w "$OUT/$name.pcap" udp portrange $((7400 + 250 * SHORE))-$((7400 + 250 * SUBSEA + 249)) \
      >"$OUT/$name.tcpdump.log" 2>&1 &
    tcpdump_pid=$!
    PIDS+=("$tcpdump_pid")
    sleep 0.5
  fi
  "$BIN/amb-rogue" --domain $SUBSEA --partition "amb-security-$$-$name" --qos "$ROOT/configs/dds/qos.xml" \
    --seconds 120 --report "$OUT/$name.rogue.json" "$@" >"$OUT/$name.rogue.log" 2>&1 &
  local rogue_pid=$!
  PIDS+=("$rogue_pid")
  sleep 0.5
  "$BIN/amb-run" "$OUT/$name.toml" --out "$OUT/$name" --timeout-s 60 >"$OUT/$name.run.log" 2>&1
  echo $? >"$OUT/$name.rc"
  # The open secured-discovery flake of Fast DDS 2.9 (docs/performance.md, "DDS Security"): now and then a
  # secured monitor never matches its peers. Said loudly and tried once more, so that the rogue cases are
  # judged on a run that started.
  if [ "$(cat "$OUT/$name.rc")" != 0 ] && grep -qE "discovery (did not complete|timed out)" "$OUT/$name.run.log" "$OUT/$name"/amb-*.log; then
    echo "$name: WARNING: secured discovery did not complete (the known flake); running once more" >&2
    rm -rf "${OUT:?}/$name"
    "$BIN/amb-run" "$OUT/$name.toml" --out "$OUT/$name" --timeout-s 60 >"$OUT/$name.run.log" 2>&1
    echo $? >"$OUT/$name.rc"
  fi
  kill -TERM "$rogue_pid"
  for _ in $(seq 50); do kill -0 "$rogue_pid" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$rogue_pid" 2>/dev/null && echo "$name: the rogue did not stop on SIGTERM" >&2
  wait "$rogue_pid" 2>/dev/null
  [ -n "$tcpdump_pid" ] && { kill -INT "$tcpdump_pid"; wait "$tcpdump_pid" 2>/dev/null; }
  echo "$name: amb-run exit $(cat "$OUT/$name.rc"); rogue: $(cat "$OUT/$name.rogue.json")"
}
rogue() { json_get "$OUT/$1.rogue.json" "['$2']"; }

# Bit-identical to amb-sim (the streams compared in run_lockstep_test.sh), and the rig's counters.
identical_to_sim() {
  $PY - "$OUT/$1/log.h5" "$OUT/sim/log.h5" <<'PYEOF'
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
for name in ["sensor_subsea", "sensor_shore", "command_shore", "command_subsea", "truth"]:
    x, y = a[name][:], b[name][:]
    if x.shape != y.shape or x.tobytes() != y.tobytes():
        sys.exit(f"{name} differs from amb-sim's ({x.shape} vs {y.shape})")
s = a["rig_status"][-1]
for f in ["rejected_commands", "late_commands", "missing_commands"]:
    if f in s.dtype.names and s[f] != 0:
        sys.exit(f"rig_status {f} = {s[f]}")
print("streams bit-identical to amb-sim, rig counters clean")
PYEOF
}

# How many of the run's sensor values (8-byte doubles, from amb-sim's log) appear in a capture.
plain_sensor_values() {
  $PY - "$OUT/$1.pcap" "$OUT/sim/log.h5" <<'PYEOF'
import sys, h5py, numpy as np
data = open(sys.argv[1], "rb").read()
v = h5py.File(sys.argv[2], "r")["sensor_subsea"]["sensor_V"][:200, 0]
print(sum(1 for x in v if x != 0.0 and np.float64(x).tobytes() in data))
PYEOF
}

"$BIN/amb-sim" "$CFG/beam_short_lockstep.toml" --out "$OUT/sim" --no-plots >"$OUT/sim.log" 2>&1 || fail "amb-sim failed"

# --- off: the rogue must succeed (so that the test can fail), forging and flooding in two runs.
# The rig took a foreign command when it logged one with the rogue's voltages, or when it stopped on one that
# claimed a later step than the one it waited for.
took_foreign() {
  grep -q "arrived while waiting" "$OUT/$1/amb-rig.log" && { echo "$1: amb-rig stopped on a foreign command"; return 0; }
  [ -f "$OUT/$1/log.h5" ] || return 1
  $PY - "$OUT/$1/log.h5" "$1" <<'PYEOF'
import sys, h5py, numpy as np
c = h5py.File(sys.argv[1], "r")["command_subsea"]["command_V"][:, 0]
n = int(np.sum((c == 0.123456) | (c == 0.654321)))
print(f"{sys.argv[2]}: the rig logged {n} commands of the rogue")
sys.exit(0 if n > 0 else 1)
PYEOF
}
config off_forge
run off_forge --flood-hz 0
grep -q "commands are unauthenticated" "$OUT/off_forge/amb-rig.log" || fail "off: amb-rig did not say that commands are unauthenticated"
[ "$(rogue off_forge sensors_read)" -gt 0 ] || fail "off: the rogue read no sensor sample (the test cannot fail)"
[ "$(rogue off_forge commands_read)" -gt 0 ] || fail "off: the rogue read no command"
[ "$(rogue off_forge forged_written)" -gt 0 ] || fail "off: the rogue forged no command"
[ "$(rogue off_forge matched_command_readers)" -gt 0 ] || fail "off: no command reader matched the rogue's writer"
took_foreign off_forge || fail "off: the rig took none of the rogue's forged commands (the test cannot fail)"
identical_to_sim off_forge >/dev/null 2>&1 && fail "off: the run with the forging rogue is the clean run"
if [ "$CAPTURE" = 1 ]; then
  n=$(plain_sensor_values off_forge)
  echo "off: $n of the first 200 sensor values in plain text in the capture"
  [ "$n" -gt 0 ] || fail "off: no sensor value found in the unsecured capture (the capture check cannot fail)"
fi
config off_flood
run off_flood --no-forge
[ "$(rogue off_flood flood_written)" -gt 1000 ] || fail "off: the rogue did not flood"
took_foreign off_flood || fail "off: the rig took none of the flood (the test cannot fail)"

# --- on: the rogue without a certificate.
config on "$OUT/pki"
run on
[ "$(cat "$OUT/on.rc")" = 0 ] || { cat "$OUT/on.run.log"; tail -20 "$OUT"/on/*.log; fail "on: amb-run failed"; }
grep -q "commands are unauthenticated" "$OUT/on/amb-rig.log" && fail "on: amb-rig says commands are unauthenticated"
identical_to_sim on || fail "on: the secured run with the rogue is not the clean run"
[ "$(rogue on sensors_read)" = 0 ] || fail "on: the rogue read $(rogue on sensors_read) sensor samples"
[ "$(rogue on commands_read)" = 0 ] || fail "on: the rogue read $(rogue on commands_read) commands"
[ "$(rogue on matched_command_readers)" = 0 ] || fail "on: a command reader matched the rogue's writer"
[ "$(rogue on flood_written)" -gt 1000 ] || fail "on: the rogue did not flood"
if [ "$CAPTURE" = 1 ]; then
  n=$(plain_sensor_values on)
  echo "on: $n of the first 200 sensor values in plain text in the capture"
  [ "$n" = 0 ] || fail "on: $n sensor values in plain text in the secured capture"
fi

# --- on+ident: a valid identity without the permission to command.
config on_ident "$OUT/pki"
run on_ident --security-dir "$OUT/pki" --identity recorder
[ "$(cat "$OUT/on_ident.rc")" = 0 ] || { cat "$OUT/on_ident.run.log"; fail "on+ident: amb-run failed"; }
[ "$(rogue on_ident participant)" = created ] || fail "on+ident: the recorder identity could not join: $(cat "$OUT/on_ident.rogue.log")"
[ "$(rogue on_ident command_writer)" = refused ] || fail "on+ident: the recorder's command writer was not refused"
grep -q "command writer refused" "$OUT/on_ident.rogue.log" || fail "on+ident: the refusal is not logged"
[ "$(rogue on_ident sensors_read)" = 0 ] || fail "on+ident: the recorder read sensor samples"
identical_to_sim on_ident || fail "on+ident: the run is not the clean run"
echo "security: the rogue commands the unsecured rig and reads it; the secured rig takes nothing from it"
exit 0
