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
# amb-design regulator: the design amb-shore makes, written as a .mat whose (4.13) residual is small; an
# experiment without [controller.regulator] is bad input (exit status 2, naming the file).
"$BIN/amb-design" regulator --experiment "$ROOT/configs/experiments/rotor_regulation_force.toml" --out "$OUT/r.mat" \
  > "$OUT/design.log" 2>&1 || { cat "$OUT/design.log"; fail "amb-design regulator exited $?"; }
$PY - "$OUT/r.mat" <<'PYEOF' || fail "the regulator's .mat does not solve (4.13)"
import sys, numpy as np, scipy.io as sio
m = sio.loadmat(sys.argv[1])
Pi, Gam, Phi, Gamma, Sd, C, De = (m[k] for k in ("Pi", "Gam", "Phi", "Gamma", "Sd", "Ce", "De"))
Pd, Sw = m["Pd"][:, :4], Sd[:4, :4]
a = np.linalg.norm(Pi @ Sw - Phi @ Pi - Gamma @ Gam - Pd) / np.linalg.norm(Pd)
b = np.linalg.norm(C @ Pi + De @ Gam) / (np.linalg.norm(C) * np.linalg.norm(Pi) + np.linalg.norm(De) * np.linalg.norm(Gam))
print(f"(4.13) from the .mat, by numpy: {a:.2e} {b:.2e}")
sys.exit(0 if a < 1e-8 and b < 1e-8 else 1)
PYEOF
"$BIN/amb-design" regulator --experiment "$ROOT/configs/experiments/rotor_regulation_none.toml" --out "$OUT/n.mat" > "$OUT/none.log" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "no \[controller.regulator\]" "$OUT/none.log" || { cat "$OUT/none.log"; fail "no regulator: exit $rc"; }
echo "regulation ok"
exit 0
