#!/usr/bin/env bash
# The fault suite (tools/amb_faults.py, configs/faults/): every fault on the beam and two on the rotor, in
# lockstep through amb-sim, each row of the table within the suite's criteria (the runner's exit status);
# then one fault through the four processes (amb-run), bit-identical to amb-sim's run of it, trip and
# handover included; and the table can fail: the rotor without its fallback through a 100 ms outage.
source "$(dirname "$0")/lib.sh"
BIN=$1
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=$(mktemp -d /tmp/amb_it_faults.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
RUNNER=("$PY" "$ROOT/tools/amb_faults.py" --build "$(dirname "$BIN")")
"${RUNNER[@]}" --rig beam --out "$OUT/suite" --json "$OUT/beam.json" > "$OUT/beam.txt" 2>&1 || { cat "$OUT/beam.txt"; fail "the beam's fault suite failed"; }
"${RUNNER[@]}" --rig rotor --only "downlink_outage_100ms" --out "$OUT/suite" > "$OUT/rotor.txt" 2>&1 || { cat "$OUT/rotor.txt"; fail "the rotor's 100 ms downlink outage failed"; }
"${RUNNER[@]}" --rig rotor --only "command_nan" --out "$OUT/suite" > "$OUT/rotor_nan.txt" 2>&1 || { cat "$OUT/rotor_nan.txt"; fail "the rotor's NaN commands failed"; }
# The table's figures are the runs' own: every fault that outlasts the watchdog's threshold tripped it.
$PY - "$OUT/beam.json" <<'PYEOF' || fail "the beam's fault table is not what the faults imply"
import json, sys
rows = {r["fault"]: r for r in json.load(open(sys.argv[1]))}
assert rows["clean"]["trips"] == 0, rows["clean"]
assert rows["loss_bernoulli_1pct"]["trips"] == 0, rows["loss_bernoulli_1pct"]
for d in ("downlink", "uplink"):
    assert rows[f"{d}_outage_1ms"]["trips"] == 0, "2 samples at 2 kHz is below the threshold"
    for ms in (10, 100, 1000):
        r = rows[f"{d}_outage_{ms}ms"]
        assert r["trips"] == 1 and r["detection_steps"] <= 3, r
        assert abs(r["fallback_s"] - ms / 1000) < 0.1, r
for k in ("nan", "inf", "out_of_range"):
    assert rows[f"command_{k}"]["trips"] == 1 and rows[f"command_{k}"]["bad_commands_applied"] == 0
print("fault table consistent")
PYEOF
# Distributed: the same fault through four processes, bit-identical to amb-sim's run.
"$BIN/amb-run" "$ROOT/configs/faults/base/beam.toml" --overlay "$ROOT/configs/faults/uplink_outage_100ms.toml" --out "$OUT/dist" > "$OUT/run.log" 2>&1 || { cat "$OUT/run.log"; fail "amb-run with the fault exited $?"; }
$PY - "$OUT/dist/log.h5" "$OUT/suite/beam/uplink_outage_100ms/log.h5" "$OUT/dist/summary.json" <<'PYEOF' || fail "the distributed fault run differs from amb-sim's"
import json, sys, h5py
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
for name in ["sensor_subsea", "sensor_shore", "command_shore", "command_subsea", "truth"]:
    if a[name][:].tobytes() != b[name][:].tobytes():
        sys.exit(f"{name} differs")
s = json.load(open(sys.argv[3]))
assert s["ok"], s["not_ok_reasons"]
assert s["safety"]["watchdog_trips"] == 1 and s["safety"]["handovers"] == 1, s["safety"]
print("distributed fault run identical to amb-sim, one trip and one handover")
PYEOF
# The suite can fail: without the fallback the rotor is not held through a 100 ms outage.
printf '[safety]\nfallback = false\n' > "$OUT/nofallback.toml"
if "${RUNNER[@]}" --rig rotor --only "downlink_outage_100ms" --overlay "$OUT/nofallback.toml" --out "$OUT/bare" > "$OUT/bare.txt" 2>&1; then
  cat "$OUT/bare.txt"; fail "the rotor without its fallback passed a 100 ms outage"
fi
grep -q "FAILED" "$OUT/bare.txt" || { cat "$OUT/bare.txt"; fail "no FAILED row without the fallback"; }
echo "fault suite ok"
exit 0
