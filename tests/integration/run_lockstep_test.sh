#!/usr/bin/env bash
# amb-run, lockstep: four processes over DDS finish a short beam experiment; summary.json says ok, stable,
# no gaps; and the logged sensor and command streams are bit-identical to amb-sim's for the same file.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_lockstep.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
"$BIN/amb-run" "$CFG/beam_short_lockstep.toml" --out "$OUT/dist" > "$OUT/run.log" 2>&1 || { cat "$OUT/run.log"; cat "$OUT"/dist/*.log; fail "amb-run exited $?"; }
"$BIN/amb-sim" "$CFG/beam_short_lockstep.toml" --out "$OUT/sim" --no-plots > "$OUT/sim.log" 2>&1 || { cat "$OUT/sim.log"; fail "amb-sim failed"; }
S=$OUT/dist/summary.json
[ "$(json_get "$S" "['ok']")" = True ] || fail "summary ok is not true"
[ "$(json_get "$S" "['stable']")" = True ] || fail "summary stable is not true"
[ "$(json_get "$S" "['samples']['gaps']")" = 0 ] || fail "gaps in the log"
[ "$(json_get "$S" "['mode']")" = lockstep ] || fail "mode"
for f in config.resolved.toml log.h5 report.md amb-rig.log amb-link.log amb-shore.log amb-monitor.log; do
  [ -s "$OUT/dist/$f" ] || fail "run folder lacks $f"
done
ls "$OUT"/dist/plots/*.png >/dev/null 2>&1 || ls "$OUT"/dist/plots/*.svg >/dev/null 2>&1 || fail "no plots"
# Bit-identical streams: compare the raw bytes of every record of the deterministic streams.
$PY - "$OUT/dist/log.h5" "$OUT/sim/log.h5" <<'PYEOF' || fail "distributed and one-process logs differ"
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
for name in ["sensor_subsea", "sensor_shore", "command_shore", "command_subsea", "truth"]:
    x, y = a[name][:], b[name][:]
    if x.shape != y.shape:
        sys.exit(f"{name}: {x.shape} vs {y.shape}")
    if x.tobytes() != y.tobytes():
        for f in x.dtype.names:
            if x[f].tobytes() != y[f].tobytes():
                i = int(np.nonzero(np.any((x[f] != y[f]).reshape(len(x), -1), axis=1))[0][0])
                sys.exit(f"{name}.{f} differs first at record {i}: {x[f][i]} vs {y[f][i]}")
    print(f"{name}: {len(x)} records identical")
if len(a["sensor_subsea"]) != 2000:
    sys.exit("expected 2000 sensor samples")
PYEOF
echo "lockstep run ok and bit-identical to amb-sim"
exit 0
