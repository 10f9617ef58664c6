#!/usr/bin/env bash
# `amb-design fallback`: gains for the rig's local controller at a rig file's own rate. The 12 kHz rotor
# gains do not hold the 6 kHz rig (spectral radius above 1 at one sample of delay); started from them, the
# search must end below 1, and print a [fallback] table that the rig-file loader takes (the printed table
# put into a copy of the 6 kHz rig file, loaded by amb-design fallback again, starts at the printed
# radius). Bad input exits 2 naming the option or the file.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_design_fallback.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
RIG6="$ROOT/configs/rigs/rotor_6khz.toml"
"$BIN/amb-design" fallback --rig-file "$RIG6" --from "$ROOT/configs/rigs/rotor.toml" --max-evaluations 300 \
  > "$OUT/gains.toml" 2> "$OUT/log" || { cat "$OUT/log" "$OUT/gains.toml"; fail "amb-design fallback exited $?"; }
cat "$OUT/gains.toml"
START=$(sed -n 's/^# (from \([0-9.]*\) \/.*/\1/p' "$OUT/gains.toml")
END=$(sed -n 's/.*spectral radius \([0-9.]*\) at one sample.*/\1/p' "$OUT/gains.toml")
$PY -c "import sys; s, e = float('$START'), float('$END'); assert s > 1.0 > e, (s, e)" \
  || fail "the search did not take the 12 kHz gains ($START) below 1 ($END) at 6 kHz"
# The printed table in place of the rig file's own: loaded again, it starts where the search ended.
$PY - "$RIG6" "$OUT/gains.toml" "$OUT/rotor_6khz_new.toml" <<'PYEOF' || fail "could not splice the table"
import re, sys
rig, table = open(sys.argv[1]).read(), open(sys.argv[2]).read()
new = re.sub(r"\[fallback\]\n(?:#.*\n|[a-z_]+ = .*\n)*", table[table.index("[fallback]"):], rig, count=1)
assert new != rig
open(sys.argv[3], "w").write(new)
PYEOF
"$BIN/amb-design" fallback --rig-file "$OUT/rotor_6khz_new.toml" --max-evaluations 1 > "$OUT/log2" 2>&1 \
  || { cat "$OUT/log2"; fail "the printed gains do not load or do not hold"; }
AGAIN=$(sed -n 's/.*start radius \([0-9.]*\) at one sample.*/\1/p' "$OUT/log2")
[ "$AGAIN" = "$END" ] || fail "the printed gains start at $AGAIN, not at the printed $END"
# Bad input.
"$BIN/amb-design" fallback --rig-file "$RIG6" --max-evaluations 0 > "$OUT/bad1" 2>&1
[ $? = 2 ] && grep -q -- "--max-evaluations = 0" "$OUT/bad1" || { cat "$OUT/bad1"; fail "--max-evaluations 0 not refused by name"; }
"$BIN/amb-design" fallback --rig-file "$OUT/absent.toml" > "$OUT/bad2" 2>&1
[ $? = 2 ] && grep -q "absent.toml" "$OUT/bad2" || { cat "$OUT/bad2"; fail "a missing rig file not refused by name"; }
echo "amb-design fallback: $START -> $END at 6 kHz from the 12 kHz gains; the printed table loads and holds"
