#!/usr/bin/env bash
# Bad input: each mistake gets exit status 2 and a message that names the key and the value.
source "$(dirname "$0")/lib.sh"
BIN=$1
T=$(mktemp -d /tmp/amb_it_bad.XXXXXX)
trap 'rm -rf "$T"' EXIT
BASE=$CFG/beam_short_lockstep.toml
# Each tool is run twice: into a run folder that does not exist (it must not be created) and into one that
# holds an earlier run (it must be left as it was: refused before anything is written or started).
check() {  # name, expected substring, file
  local name=$1 want=$2 file=$3
  for tool in amb-run amb-sim; do
    for out in "$T/out_$name" "$T/earlier_$name"; do
      rm -rf "$T/earlier_$name"; mkdir -p "$T/earlier_$name"; echo '{"ok": true}' > "$T/earlier_$name/summary.json"
      set +e
      "$BIN/$tool" "$file" --out "$out" > "$T/$name.$tool.log" 2>&1
      local rc=$?
      set -e
      [ $rc -eq 2 ] || { cat "$T/$name.$tool.log"; fail "$tool $name: exit $rc, expected 2"; }
      grep -qF -- "$want" "$T/$name.$tool.log" || { cat "$T/$name.$tool.log"; fail "$tool $name: message lacks '$want'"; }
      [ ! -e "$T/out_$name" ] || fail "$tool $name: created the run folder $T/out_$name"
      [ "$(ls "$T/earlier_$name")" = "summary.json" ] && [ "$(cat "$T/earlier_$name/summary.json")" = '{"ok": true}' ] \
        || fail "$tool $name: changed the earlier run folder: $(ls "$T/earlier_$name")"
    done
  done
  echo "ok: $name -> $(grep -F -- "$want" "$T/$name.amb-sim.log" | head -1 | sed 's/^\(\[[^]]*\] \)*//')"
}
mk() { sed "$1" "$BASE" | sed "s|rig_file = \"../../../configs/rigs/beam.toml\"|rig_file = \"$ROOT/configs/rigs/beam.toml\"|" > "$T/$2.toml"; }
mk 's/^duration_s = 1.0/duration_s = 1.0\nspeling_mistake = 3/' unknown_key;      check unknown_key "speling_mistake: unknown key" "$T/unknown_key.toml"
mk 's/^duration_s = 1.0/duration_s = "long"/' wrong_type;                          check wrong_type 'duration_s = "long": must be a number' "$T/wrong_type.toml"
mk 's/^duration_s = 1.0/duration_s = -1.0/' neg_duration;                          check neg_duration "duration_s = -1: must be in (0, 3600]" "$T/neg_duration.toml"
mk 's/^duration_s = 1.0/duration_s = 0/' zero_duration;                            check zero_duration "duration_s = 0: must be in (0, 3600]" "$T/zero_duration.toml"
mk 's/^cable_length_km = 100.0/cable_length_km = 100.0\nvelocity_factor = 1.4/' vf; check vf "link.uplink.velocity_factor = 1.4" "$T/vf.toml"
mk 's/^cable_length_km = 200.0/delay_s = -0.001/' neg_delay;                       check neg_delay "link.downlink.delay_s = -0.001" "$T/neg_delay.toml"
mk 's|^rig_file = .*|rig_file = "/nonexistent/beam.toml"|' missing_rig;             check missing_rig '/nonexistent/beam.toml' "$T/missing_rig.toml"
mk '$a [run]\nhost_check_s = 2' host_check_lockstep;       check host_check_lockstep "run.host_check_s = 2: applies to mode = \"realtime\" only" "$T/host_check_lockstep.toml"
# A rig file with a zero sample rate.
sed 's/^sample_rate_hz = 2000.0/sample_rate_hz = 0.0/' "$ROOT/configs/rigs/beam.toml" > "$T/beam_bad.toml"
sed "s|^rig_file = .*|rig_file = \"$T/beam_bad.toml\"|" "$BASE" > "$T/bad_rate.toml";  check bad_rate "sampling.sample_rate_hz = 0: must be > 0" "$T/bad_rate.toml"
# The three numbers of issue 14 in the rotor demo: each ran into a lost rotor before; now each is refused
# before the run, naming the key, the value and the range that follows from the rig file (or from physics).
mkrotor() { sed "$1" "$ROOT/configs/experiments/demo.toml" | sed "s|^rig_file = .*|rig_file = \"$ROOT/configs/rigs/rotor.toml\"|" > "$T/$2.toml"; }
mkrotor '0,/^unbalance_kg_m = .*/s//unbalance_kg_m = 1e308/' unbalance; check unbalance "plant.unbalance[0].unbalance_kg_m = 1e+308: must be in [0, " "$T/unbalance.toml"
mkrotor '0,/^phase_deg = .*/s//phase_deg = -1e308/' phase;             check phase "plant.unbalance[0].phase_deg = -1e+308: must be in [-360, 360]" "$T/phase.toml"
mkrotor 's/^from_rpm = .*/from_rpm = 1e308/' from_rpm;                  check from_rpm "plant.speed.from_rpm = 1e+308: must be in [0, 18000] (the rig file's max_speed_rpm)" "$T/from_rpm.toml"
# A missing experiment file.
set +e; "$BIN/amb-run" "$T/nope.toml" > "$T/nope.log" 2>&1; rc=$?; set -e
[ $rc -eq 2 ] && grep -q "nope.toml" "$T/nope.log" || { cat "$T/nope.log"; fail "missing experiment file: exit $rc"; }
echo "ok: missing file -> $(grep nope.toml "$T/nope.log" | head -1 | sed 's/.*\] //')"
echo "all bad inputs rejected with exit status 2"
exit 0
