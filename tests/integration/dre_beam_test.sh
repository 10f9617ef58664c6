#!/usr/bin/env bash
# Issue 17's beam figures on a shortened run in lockstep amb-sim (tests/integration/overlays/
# beam_rail_short.toml over beam_ramp_1200_none.toml and beam_dre_ramp_1200.toml: lift-off, 0 -> 1200 rpm
# at 480 rpm/s, 1200 rpm held): without the regulator the largest tilt while 1200 rpm is held is 70-90 % of
# the rail angle (figure 6.12) and no rail is touched after the lift-off; with the differential regulator
# the 1X tilt there is at most 20 % of that without, no rail touched either. The same unregulated run on
# beam.toml's beam (configs/rigs/beam_12khz.toml, whose magnets allow no unbalance that could tilt it so
# far) falls outside the band: the check can fail.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_dre_beam.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
OVERLAY=$ROOT/tests/integration/overlays/beam_rail_short.toml
run() {  # run NAME EXPERIMENT.toml [more overlays]
  local name=$1 exp=$2
  shift 2
  local extra=()
  for o in "$@"; do extra+=(--overlay "$o"); done
  "$BIN/amb-sim" "$exp" --overlay "$OVERLAY" "${extra[@]}" --out "$OUT/$name" --no-plots > "$OUT/$name.log" 2>&1 ||
    { cat "$OUT/$name.log"; fail "amb-sim ($name) exited $?"; }
}
run none "$ROOT/configs/experiments/beam_ramp_1200_none.toml"
run dre "$ROOT/configs/experiments/beam_dre_ramp_1200.toml"
# beam.toml's beam (at 12 kHz, the same delay) under the same soft LQG: the band's check must fail there.
printf 'rig_file = "%s"\n' "$ROOT/configs/rigs/beam_12khz.toml" > "$OUT/old_beam.toml"
run old "$ROOT/configs/experiments/beam_ramp_1200_none.toml" "$OUT/old_beam.toml"
$PY - "$OUT" "$ROOT/tools" <<'PYEOF' || fail "the beam's figures are not met"
import json, os, sys
out, tools = sys.argv[1], sys.argv[2]
sys.path.insert(0, tools)
from amb_dre import RAIL_RAD, RAIL_BAND, rail_band_ok  # noqa: E402
from amb_regulation import touchdowns_after, window  # noqa: E402
s = {k: json.load(open(os.path.join(out, k, "summary.json"))) for k in ("none", "dre", "old")}
td = {k: touchdowns_after(os.path.join(out, k, "log.h5"), window(s[k], "lift_off")["t1_s"]) for k in s}
hold = {k: window(s[k], "hold_1200rpm")["channels"]["THETA"] for k in s}
peak = {k: hold[k]["vib_0pk_m"] / RAIL_RAD for k in s}
ratio = hold["dre"]["vib_1x_m"] / hold["none"]["vib_1x_m"]
for k in s:
    print(f"{k:5s} largest tilt at 1200 rpm {100 * peak[k]:5.1f} % of the rail, 1X {1e3 * hold[k]['vib_1x_m']:.3g} mrad, "
          f"touchdowns after lift-off {td[k]}, stable {s[k]['stable']}")
print(f"1X tilt with the DRE over without: {100 * ratio:.3g} % (<= 20)")
ok = rail_band_ok(peak["none"], td["none"]) and s["none"]["stable"]
ok = ok and ratio <= 0.20 and td["dre"] == 0 and s["dre"]["stable"]
ok = ok and not rail_band_ok(peak["old"], td["old"])  # beam.toml's beam: outside the band
sys.exit(0 if ok else 1)
PYEOF
echo "dre beam ok"
exit 0
