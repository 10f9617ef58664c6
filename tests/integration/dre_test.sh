#!/usr/bin/env bash
# Issue 17's rotor figure on a shortened sweep in lockstep amb-sim (tests/integration/overlays/
# dre_sweep_short.toml over rotor_dre_sweep.toml and rotor_sweep_none.toml: 2000 rpm, the differential
# regulator switched on at 0.5 s, then 2000 -> 4500 rpm at 1250 rpm/s): the 1X control voltage with the
# regulator (the voltage regulated, the anti-stable zero dynamics on their bounded solution) against without
# it, per window and channel: at most 30 % (the done-when) at 2000 rpm and through the sweep; all three runs
# stable without touchdown. The dissertation's K_r-stabilized DRE regulating the AMB force
# (rotor_dre_sweep_stabilized.toml) runs too: its force 1X at most 15 %, its control voltage's 1X at most
# 55 % at 2000 rpm (it keeps the current that cancels the negative stiffness: README, "The differential
# regulator"). Then amb-design regulator writes both designs (K_r placing the mirrored poles, J1 lowered;
# the bounded one without K_r), and a bad method is bad input.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_dre.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
for run in rotor_sweep_none rotor_dre_sweep rotor_dre_sweep_stabilized; do
  "$BIN/amb-sim" "$ROOT/configs/experiments/$run.toml" --overlay "$ROOT/tests/integration/overlays/dre_sweep_short.toml" \
    --out "$OUT/$run" --no-plots > "$OUT/$run.log" 2>&1 || { cat "$OUT/$run.log"; fail "amb-sim ($run) exited $?"; }
done
$PY - "$OUT"/rotor_sweep_none/summary.json "$OUT"/rotor_dre_sweep/summary.json \
  "$OUT"/rotor_dre_sweep_stabilized/summary.json <<'PYEOF' || fail "the DRE figures are not met"
import json, sys
none, dre, stab = (json.load(open(p)) for p in sys.argv[1:4])
for s in (none, dre, stab):
    assert s["stable"] and s["touchdown_events"] == 0, (s["name"], s["stable"], s["touchdown_events"])
wn = {w["label"]: w for w in none["windows"]}
ok = True
# (control voltage 1X, AMB force 1X) at most, of without; None: not held
limits = {
    "rotor_dre_sweep": {"regulator_on": (0.30, None), "sweep_2000_3250rpm": (0.30, None),
                        "sweep_3250_4500rpm": (0.30, None)},
    "rotor_dre_sweep_stabilized": {"regulator_on": (0.55, 0.15), "sweep_2000_3250rpm": (0.40, 0.15),
                                   "sweep_3250_4500rpm": (0.30, 0.15)},
}
for run in (dre, stab):
    for w in run["windows"]:
        if w["label"] not in limits[run["name"]]:
            continue
        v_max, f_max = limits[run["name"]][w["label"]]
        for ch, c in w["channels"].items():
            n = wn[w["label"]]["channels"][ch]
            v, f = c["ctl_1x_V"] / n["ctl_1x_V"], c["force_1x_N"] / n["force_1x_N"]
            print(f"{run['name']:27s} {w['label']:20s} {ch:5s} ctl 1X {100 * v:5.1f} % (<= {100 * v_max:.0f})"
                  f"   force 1X {100 * f:5.1f} %" + (f" (<= {100 * f_max:.0f})" if f_max else ""))
            ok = ok and v <= v_max and (f_max is None or f <= f_max)
sys.exit(0 if ok else 1)
PYEOF
"$BIN/amb-design" regulator --experiment "$ROOT/configs/experiments/rotor_dre_sweep_stabilized.toml" --out "$OUT/d.mat" \
  > "$OUT/design.log" 2>&1 || { cat "$OUT/design.log"; fail "amb-design regulator (dre) exited $?"; }
grep -q "K_r by the unified gradient method" "$OUT/design.log" || { cat "$OUT/design.log"; fail "no K_r report"; }
$PY - "$OUT/d.mat" <<'PYEOF' || fail "the DRE design's .mat is not what it says"
import sys, numpy as np, scipy.io as sio
m = sio.loadmat(sys.argv[1])
k = int(m["anti_stable"][0, 0])
G, L, K, Lr = m["Gamma_zero"], m["Lambda"], m["K_r"], m["desired_poles"]
F = G + L @ K
placed = np.sort_complex(np.linalg.eigvals(F[:k, :k]))
want = np.sort_complex(np.linalg.eigvals(Lr))
print(f"anti-stable {k}, J1 {m['J1'][0, 0]:.4e} after {int(m['iterations'][0, 0])} iterations; "
      f"placed poles off by {np.max(np.abs(placed - want)):.2e}; max Re eig(F) {np.max(np.linalg.eigvals(F).real):.3f}")
ok = k > 0 and np.max(np.abs(placed - want)) < 1e-6 * np.max(np.abs(want)) and np.max(np.linalg.eigvals(F).real) < 0
ok = ok and m["J1"][0, 0] < m["J1_start"][0, 0]
sys.exit(0 if ok else 1)
PYEOF
"$BIN/amb-design" regulator --experiment "$ROOT/configs/experiments/rotor_dre_sweep.toml" --out "$OUT/db.mat" \
  > "$OUT/design_b.log" 2>&1 || { cat "$OUT/design_b.log"; fail "amb-design regulator (bounded) exited $?"; }
$PY - "$OUT/db.mat" <<'PYEOF' || fail "the bounded DRE design's .mat is not what it says"
import sys, numpy as np, scipy.io as sio
m = sio.loadmat(sys.argv[1])
k, sol = int(m["anti_stable"][0, 0]), str(m["anti_stable_solution"][0])
ev = np.linalg.eigvals(m["F"])
print(f"bounded: anti-stable {k}, solution {sol}, |K_r| {np.abs(m['K_r']).max():.1e}, "
      f"F's eigenvalues with Re > 0: {int(np.sum(ev.real > 0))}")
sys.exit(0 if k == 4 and sol == "bounded" and np.abs(m["K_r"]).max() == 0 and np.sum(ev.real > 0) == k else 1)
PYEOF
sed 's/^method = "dre"/method = "spline"/' "$ROOT/configs/experiments/rotor_dre_sweep.toml" > "$OUT/bad.toml"
sed -i 's|"../rigs/rotor.toml"|"'"$ROOT"'/configs/rigs/rotor.toml"|' "$OUT/bad.toml"
"$BIN/amb-design" regulator --experiment "$OUT/bad.toml" --out "$OUT/b.mat" > "$OUT/bad.log" 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "controller.regulator.method" "$OUT/bad.log" && grep -q "spline" "$OUT/bad.log" || { cat "$OUT/bad.log"; fail "bad method: exit $rc"; }
echo "dre ok"
exit 0
