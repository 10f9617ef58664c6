#!/usr/bin/env bash
# Lockstep throughput of the beam demo, in simulated seconds per wall second: the one-process reference
# (amb-sim) against the distributed run (amb-run: four processes over Fast DDS), measured in the same
# invocation, and the ratio distributed / one-process.
#
#   bench/lockstep_throughput.sh BUILD_DIR [--runs N] [--experiment FILE] [--json FILE] [--security-dir DIR]
#
# With --security-dir DIR (`./amb pki DIR` for the experiment's domains) every distributed run is followed by
# the same run secured (DDS Security, [dds] security_dir = DIR), and the secured median and the ratio
# secured / unsecured are printed too.
# What is timed (plots and discovery are never included):
#   amb-sim   its own figure "simulated X s in Y s wall": Y runs from building the plant and the controller
#             to closing the HDF5 log (the loop itself, with every sample logged); --no-plots.
#   amb-run   the run phase, from the log line of amb-run "all processes ready after ... starting" (START
#             is sent right after it) to the monitor's "log closed with N truth samples" (every sample of
#             every stream logged, log closed), minus the monitor's fixed settle period of 0.3 s
#             (monitor/monitor_app.cpp waits 300 ms after the last sample for the other streams). Process
#             start-up, discovery, and the run folder with its gnuplot plots come before or after these
#             two lines. The whole command's wall time is printed as well, for information.
# Both spdlog timestamps come from the system clock of this host (millisecond resolution).
set -euo pipefail

usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }

if [[ $# -lt 1 || "$1" == -h || "$1" == --help ]]; then
  usage
  [[ $# -lt 1 ]] && exit 2 || exit 0
fi
BUILD=$(cd "$1" && pwd)
shift
RUNS=3
EXPERIMENT=configs/experiments/beam_demo.toml
JSON=""
SECURITY_DIR=""
SETTLE_S=0.3
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) RUNS=$2; shift 2 ;;
    --experiment) EXPERIMENT=$2; shift 2 ;;
    --json) JSON=$2; shift 2 ;;
    --security-dir) SECURITY_DIR=$(cd "$2" && pwd); shift 2 ;;
    *) echo "lockstep_throughput.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
if [[ -n "$JSON" && "$JSON" != /* ]]; then JSON="$PWD/$JSON"; fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
for b in amb-sim amb-run amb-rig amb-link amb-shore amb-monitor; do
  if [[ ! -x "$BUILD/bin/$b" ]]; then
    echo "lockstep_throughput.sh: $BUILD/bin/$b not found (build amb-sim amb-run amb-rig amb-link amb-shore amb-monitor)" >&2
    exit 2
  fi
done
[[ -f "$EXPERIMENT" ]] || { echo "lockstep_throughput.sh: $EXPERIMENT: file not found" >&2; exit 2; }

TMP=$(mktemp -d /tmp/amb_lockstep_bench.XXXXXX)
trap 'rm -rf "$TMP"' EXIT

# Seconds since midnight of the first "[HH:MM:SS.mmm]" stamp on the first line matching $2 in file $1.
stamp_of() {
  grep -m1 -- "$2" "$1" | sed -n 's/^\[\([0-9][0-9]\):\([0-9][0-9]\):\([0-9][0-9]\.[0-9]*\)\].*/\1 \2 \3/p' |
    awk '{ printf "%.3f\n", $1 * 3600 + $2 * 60 + $3 }'
}
median() { sort -g | awk '{ v[NR] = $1 } END { if (NR == 0) print "nan"; else if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
now_s() { date +%s.%N; }

echo "lockstep throughput of $EXPERIMENT, $RUNS runs each (simulated seconds per wall second)"
SIM_RATES=()
RUN_RATES=()
SEC_RATES=()
# The secured copy of the experiment: its rig file by absolute path, and [dds] security_dir.
if [[ -n "$SECURITY_DIR" ]]; then
  SECURED="$TMP/secured.toml"
  exp_dir=$(cd "$(dirname "$EXPERIMENT")" && pwd)
  rig_file=$(sed -n 's/^rig_file = "\(.*\)"/\1/p' "$EXPERIMENT")
  [[ -n "$rig_file" ]] || rig_file="../rigs/$(sed -n 's/^rig = "\(.*\)"/\1/p' "$EXPERIMENT").toml"
  [[ "$rig_file" == /* ]] || rig_file="$exp_dir/$rig_file"
  sed -e "/^rig_file = /d" -e "s|^rig = \(.*\)|rig = \1\nrig_file = \"$rig_file\"|" "$EXPERIMENT" > "$SECURED"
  if grep -q '^\[dds\]' "$SECURED"; then
    sed -i "s|^\[dds\]|[dds]\nsecurity_dir = \"$SECURITY_DIR\"|" "$SECURED"
  else
    printf '\n[dds]\nsecurity_dir = "%s"\n' "$SECURITY_DIR" >> "$SECURED"
  fi
fi
for ((i = 1; i <= RUNS; ++i)); do
  out="$TMP/sim$i"
  t0=$(now_s)
  status=0
  "$BUILD/bin/amb-sim" "$EXPERIMENT" --out "$out" --no-plots > "$out.log" 2>&1 || status=$?
  [[ $status -eq 0 ]] || echo "  amb-sim  run $i: exit status $status (figures below are still from its log)"
  t1=$(now_s)
  line=$(grep -m1 'simulated .* s in .* s wall' "$out.log" || true)
  if [[ -z "$line" ]]; then
    echo "  amb-sim run $i: no \"simulated X s in Y s wall\" line"; continue
  fi
  read -r sim_s wall_s < <(sed -n 's/.*simulated \([0-9.]*\) s in \([0-9.]*\) s wall.*/\1 \2/p' <<< "$line")
  rate=$(awk -v a="$sim_s" -v b="$wall_s" 'BEGIN { printf "%.3f", a / b }')
  SIM_RATES+=("$rate")
  printf '  amb-sim  run %d: %6.3f s simulated in %6.3f s wall -> %7.3f sim s / wall s   (whole command %.2f s)\n' \
    "$i" "$sim_s" "$wall_s" "$rate" "$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')"
done
# distributed LABEL EXPERIMENT OUT: one amb-run, its rate appended to RATE (empty when it has no figure).
distributed() {
  local label=$1 experiment=$2 out=$3 i=$4
  RATE=""
  t0=$(now_s)
  status=0
  "$BUILD/bin/amb-run" "$experiment" --out "$out" > "$out.log" 2>&1 || status=$?
  t1=$(now_s)
  if [[ $status -ne 0 ]]; then
    echo "  $label run $i: exit status $status (the figures below are still from its logs):"
    grep -m2 -E '\[error\]|ok=false' "$out.log" | sed 's/^/    /' || true
  fi
  start=$(stamp_of "$out.log" 'all processes ready after')
  end=$(stamp_of "$out/amb-monitor.log" 'log closed with')
  sim_s=$(grep -m1 'all processes ready after' "$out.log" | sed -n 's/.* mode, \([0-9.eE+-]*\) s,.*/\1/p')
  if [[ -z "$start" || -z "$end" || -z "$sim_s" ]]; then
    echo "  $label run $i: start or end line missing in $out.log / amb-monitor.log"; tail -5 "$out.log" | sed 's/^/    /'
    return
  fi
  wall_s=$(awk -v a="$start" -v b="$end" -v s="$SETTLE_S" 'BEGIN { d = b - a; if (d < 0) d += 86400; printf "%.3f", d - s }')
  rate=$(awk -v a="$sim_s" -v b="$wall_s" 'BEGIN { printf "%.3f", a / b }')
  RATE=$rate
  printf '  %s run %d: %6.3f s simulated in %6.3f s wall -> %7.3f sim s / wall s   (whole command %.2f s)\n' \
    "$label" "$i" "$sim_s" "$wall_s" "$rate" "$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')"
}
for ((i = 1; i <= RUNS; ++i)); do
  distributed "amb-run " "$EXPERIMENT" "$TMP/run$i" "$i"
  [[ -n "$RATE" ]] && RUN_RATES+=("$RATE")
  if [[ -n "$SECURITY_DIR" ]]; then
    distributed "secured " "$SECURED" "$TMP/sec$i" "$i"
    [[ -n "$RATE" ]] && SEC_RATES+=("$RATE")
  fi
done

SIM_MED=$(printf '%s\n' "${SIM_RATES[@]}" | grep . | median || true)
RUN_MED=$(printf '%s\n' "${RUN_RATES[@]}" | grep . | median || true)
SIM_MED=${SIM_MED:-nan}
RUN_MED=${RUN_MED:-nan}
RATIO=$(awk -v a="$RUN_MED" -v b="$SIM_MED" 'BEGIN { if (a == "nan" || b == "nan" || b == 0) print "nan"; else printf "%.3f", a / b }')
echo "  median: one-process (amb-sim) $SIM_MED, distributed (amb-run) $RUN_MED sim s / wall s;" \
  "ratio distributed / one-process $RATIO"
echo "LOCKSTEP_THROUGHPUT sim_median=$SIM_MED run_median=$RUN_MED ratio=$RATIO runs=$RUNS"
SEC_MED=nan
SEC_RATIO=nan
if [[ -n "$SECURITY_DIR" ]]; then
  SEC_MED=$(printf '%s\n' "${SEC_RATES[@]}" | grep . | median || true)
  SEC_MED=${SEC_MED:-nan}
  SEC_RATIO=$(awk -v a="$SEC_MED" -v b="$RUN_MED" 'BEGIN { if (a == "nan" || b == "nan" || b == 0) print "nan"; else printf "%.3f", a / b }')
  echo "  median: secured distributed $SEC_MED sim s / wall s; ratio secured / unsecured $SEC_RATIO"
  echo "LOCKSTEP_THROUGHPUT_SECURED run_median=$RUN_MED secured_median=$SEC_MED ratio=$SEC_RATIO runs=$RUNS"
fi
if [[ -n "$JSON" ]]; then
  join() { local IFS=,; echo "$*"; }
  cat > "$JSON" << EOF
{
  "benchmark": "lockstep_throughput",
  "experiment": "$EXPERIMENT",
  "unit": "simulated s per wall s",
  "amb_sim": {"runs": [$(join "${SIM_RATES[@]}")], "median": $([[ $SIM_MED == nan ]] && echo null || echo "$SIM_MED")},
  "amb_run": {"runs": [$(join "${RUN_RATES[@]}")], "median": $([[ $RUN_MED == nan ]] && echo null || echo "$RUN_MED")},
  "ratio_distributed_vs_one_process": $([[ $RATIO == nan ]] && echo null || echo "$RATIO"),
  "amb_run_secured": {"runs": [$(join "${SEC_RATES[@]}")], "median": $([[ $SEC_MED == nan ]] && echo null || echo "$SEC_MED")},
  "ratio_secured_vs_unsecured": $([[ $SEC_RATIO == nan ]] && echo null || echo "$SEC_RATIO")
}
EOF
  echo "  wrote $JSON"
fi
[[ ${#SIM_RATES[@]} -gt 0 && ${#RUN_RATES[@]} -gt 0 ]]
