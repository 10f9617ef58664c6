#!/usr/bin/env bash
# The done-when figures of issue 16 on short lockstep runs of amb-sim (tests/integration/overlays/
# regulation_short.toml over the 6000 rpm experiments, 6 samples of loop delay): in the regulator_on window
# the regulated quantity's 1X is at most 10 % of its regulator_off value on every channel (the displacement
# regulator: the vibration's 1X; the force regulator: the AMB force's 1X), the force regulator cuts the 1X
# control voltage by at least 60 % on every channel, and every run is stable without touchdown.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_regulation.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
for target in displacement force; do
  "$BIN/amb-sim" "$ROOT/configs/experiments/rotor_regulation_$target.toml" --overlay "$ROOT/tests/integration/overlays/regulation_short.toml" \
    --out "$OUT/$target" --no-plots > "$OUT/$target.log" 2>&1 || { cat "$OUT/$target.log"; fail "amb-sim ($target) exited $?"; }
done
$PY - "$OUT/displacement/summary.json" "$OUT/force/summary.json" <<'PYEOF' || fail "the regulation figures are not met"
import json, sys
ok = True
for path, quantity in ((sys.argv[1], "vib_1x_m"), (sys.argv[2], "force_1x_N")):
    s = json.load(open(path))
    assert s["stable"] and s["touchdown_events"] == 0, (path, s["stable"], s["touchdown_events"])
    reg = s["regulation"]
    assert reg is not None, "no regulator_off / regulator_on windows"
    for ch, c in reg["channels"].items():
        r = c[quantity + "_ratio"]
        print(f"{s['name']:32s} {ch:5s} {quantity:10s} on/off {100 * r:6.2f} %   ctl 1X on/off {100 * c['ctl_1x_V_ratio']:6.2f} %")
        ok = ok and r is not None and r <= 0.10
        if quantity == "force_1x_N":
            ok = ok and c["ctl_1x_V_ratio"] <= 0.40
sys.exit(0 if ok else 1)
PYEOF
echo "regulation ok"
exit 0
