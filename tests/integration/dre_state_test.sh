#!/usr/bin/env bash
# Issue 17's figure 6.3 (state feedback) on a shortened sweep in lockstep amb-sim (tests/integration/overlays/
# dre_sweep_short.toml over rotor_dre_sweep_state.toml and rotor_sweep_none_state.toml: 2000 rpm, the
# differential regulator switched on at 0.5 s, then 2000 -> 4500 rpm at 1250 rpm/s; the baseline's regulator
# never switched on, regulator_never_on_short.toml): the controller on the plant's truth
# ([controller.regulator] feedback = "state"), the 1X control voltage with the regulator at most 30 % of
# without it per window and channel, both runs stable without touchdown. Then the state feedback refused
# where there is no truth: amb-run and amb-shore (exit 2, naming the key and the value), and with method =
# "constant".
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_dre_state.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
SHORT="$ROOT/tests/integration/overlays/dre_sweep_short.toml"
"$BIN/amb-sim" "$ROOT/configs/experiments/rotor_sweep_none_state.toml" --overlay "$SHORT" \
  --overlay "$ROOT/tests/integration/overlays/regulator_never_on_short.toml" --out "$OUT/none" --no-plots \
  > "$OUT/none.log" 2>&1 || { cat "$OUT/none.log"; fail "amb-sim (rotor_sweep_none_state) exited $?"; }
"$BIN/amb-sim" "$ROOT/configs/experiments/rotor_dre_sweep_state.toml" --overlay "$SHORT" --out "$OUT/dre" \
  --no-plots > "$OUT/dre.log" 2>&1 || { cat "$OUT/dre.log"; fail "amb-sim (rotor_dre_sweep_state) exited $?"; }
$PY - "$OUT"/none/summary.json "$OUT"/dre/summary.json <<'PYEOF' || fail "the state-feedback DRE figures are not met"
import json, sys
none, dre = (json.load(open(p)) for p in sys.argv[1:3])
for s in (none, dre):
    assert s["stable"] and s["touchdown_events"] == 0, (s["name"], s["stable"], s["touchdown_events"])
    assert "state_feedback" in s, s["name"]  # amb-sim says it ran on the truth
wn = {w["label"]: w for w in none["windows"]}
ok, seen = True, 0
for w in dre["windows"]:
    if w["label"] not in ("regulator_on", "sweep_2000_3250rpm", "sweep_3250_4500rpm"):
        continue
    for ch, c in w["channels"].items():
        v = c["ctl_1x_V"] / wn[w["label"]]["channels"][ch]["ctl_1x_V"]
        print(f"state feedback {w['label']:20s} {ch:5s} ctl 1X {100 * v:5.1f} % of without (<= 30)")
        ok = ok and v <= 0.30
        seen += 1
sys.exit(0 if ok and seen == 12 else 1)
PYEOF
# amb-run has no truth: refused before any process starts.
"$BIN/amb-run" "$ROOT/configs/experiments/rotor_dre_sweep_state.toml" --out "$OUT/run" > "$OUT/run.log" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q 'controller.regulator.feedback = "state"' "$OUT/run.log" && grep -q "amb-run" "$OUT/run.log" \
  || { cat "$OUT/run.log"; fail "amb-run with feedback = \"state\": exit $rc"; }
# Nor amb-shore, given the file directly.
"$BIN/amb-shore" --config "$ROOT/configs/experiments/rotor_dre_sweep_state.toml" > "$OUT/shore.log" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q 'controller.regulator.feedback = "state"' "$OUT/shore.log" && grep -q "amb-shore" "$OUT/shore.log" \
  || { cat "$OUT/shore.log"; fail "amb-shore with feedback = \"state\": exit $rc"; }
# Nor with the constant-speed regulator (a method without the truth path).
sed 's/^method = "dre"/method = "constant"/; s/^anti_stable = "bounded".*//' \
  "$ROOT/configs/experiments/rotor_dre_sweep_state.toml" > "$OUT/bad.toml"
sed -i 's|"../rigs/rotor.toml"|"'"$ROOT"'/configs/rigs/rotor.toml"|' "$OUT/bad.toml"
"$BIN/amb-sim" "$OUT/bad.toml" --out "$OUT/bad" --no-plots > "$OUT/bad.log" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "controller.regulator.feedback" "$OUT/bad.log" || { cat "$OUT/bad.log"; fail "feedback with constant: exit $rc"; }
echo "dre state feedback ok"
exit 0
