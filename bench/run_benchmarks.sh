#!/usr/bin/env bash
# Runs every benchmark binary that exists in BUILD_DIR/bin (builds nothing: beam_bench, link_bench,
# rotor_bench, monitor_bench, monitor_feed_bench, dds_hop_bench, link_accuracy_bench, udp_exchange_bench and any other
# *_bench), then bench/lockstep_throughput.sh, and prints their figures and a summary block of medians and
# ratios. dds_hop_bench and lockstep_throughput.sh also run secured (DDS Security, keys from tools/amb_pki.sh
# in the output folder), beside the unsecured cases of the same run. Called by `./amb bench`.
#
#   bench/run_benchmarks.sh BUILD_DIR [--min-time S] [--monitor-minutes M] [--feed-seconds S]
#                           [--lockstep-runs N] [--out DIR]
#
#   --min-time S          Google Benchmark --benchmark_min_time per benchmark (default 0.1)
#   --monitor-minutes M   simulated minutes of 12 kHz samples for monitor_bench (default 0.2)
#   --feed-seconds S      wall seconds of 12 kHz streams into the real amb-monitor (default 20; the
#                         10-minute figure of the README: --feed-seconds 600)
#   --lockstep-runs N     runs of amb-sim and of amb-run each in lockstep_throughput.sh (default 3)
#   --out DIR             keep the JSON figures of every benchmark in DIR (default: a temporary folder)
#
# A benchmark whose binary is missing is skipped with a note; the exit status is 1 when a benchmark that
# ran failed, else 0. On the 2-core reference machine the whole set takes about 2-3 minutes.
set -uo pipefail

usage() { sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; }
if [[ $# -lt 1 || "$1" == -h || "$1" == --help ]]; then
  usage
  [[ $# -lt 1 ]] && exit 2 || exit 0
fi
BUILD=$(cd "$1" && pwd) || { echo "run_benchmarks.sh: $1: no such build folder" >&2; exit 2; }
shift
MIN_TIME=0.1
MONITOR_MINUTES=0.2
FEED_SECONDS=20
LOCKSTEP_RUNS=3
OUT=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --min-time) MIN_TIME=$2; shift 2 ;;
    --monitor-minutes) MONITOR_MINUTES=$2; shift 2 ;;
    --feed-seconds) FEED_SECONDS=$2; shift 2 ;;
    --lockstep-runs) LOCKSTEP_RUNS=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    *) echo "run_benchmarks.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"  # the benchmarks read configs/ relative to the repository top
if [[ -z "$OUT" ]]; then
  OUT=$(mktemp -d /tmp/amb_bench.XXXXXX)
  trap 'rm -rf "$OUT"' EXIT
else
  mkdir -p "$OUT"
  OUT=$(cd "$OUT" && pwd)
fi
BIN="$BUILD/bin"
PY=/usr/bin/python3
FAILED=()
SKIPPED=()
SUMMARY=()
T_START=$(date +%s)

banner() { printf '\n===== %s =====\n' "$*"; }

# run NAME CMD...: runs one benchmark with its output on the terminal and in $OUT/NAME.txt.
run() {
  local name=$1
  shift
  banner "$name: $*"
  local t0 rc
  t0=$(date +%s)
  timeout 600 "$@" 2>&1 | tee "$OUT/$name.txt"
  rc=${PIPESTATUS[0]}
  echo "($name: exit status $rc, $(($(date +%s) - t0)) s)"
  [[ $rc -eq 0 ]] || FAILED+=("$name (exit status $rc)")
  return "$rc"
}

# Google Benchmark results (JSON) as summary lines: name, real time, and the user counters.
gbench_summary() {
  [[ -x $PY ]] || { echo "  (no $PY: see the table above)"; return; }
  "$PY" - "$1" << 'EOF'
import json, sys
try:
    data = json.load(open(sys.argv[1]))
except Exception as e:
    print(f"  (cannot read {sys.argv[1]}: {e})")
    sys.exit(0)
skip = {"name", "run_name", "run_type", "repetitions", "repetition_index", "threads", "iterations",
        "real_time", "cpu_time", "time_unit", "family_index", "per_family_instance_index", "aggregate_name",
        "aggregate_unit", "error_occurred", "error_message"}
for b in data.get("benchmarks", []):
    if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
        continue
    extra = "  ".join(f"{k}={v:.4g}" for k, v in b.items() if k not in skip and isinstance(v, (int, float)))
    err = f"  ERROR: {b.get('error_message')}" if b.get("error_occurred") else ""
    print(f"  {b['name']:<40} {b['real_time']:>10.3f} {b['time_unit']:<3} (cpu {b['cpu_time']:.3f}){'  ' + extra if extra else ''}{err}")
EOF
}

# --- Google Benchmark binaries -------------------------------------------------------------------------
KNOWN=(beam_bench link_bench rotor_bench monitor_bench monitor_feed_bench dds_hop_bench link_accuracy_bench udp_exchange_bench)
for name in beam_bench link_bench rotor_bench; do
  if [[ ! -x "$BIN/$name" ]]; then
    SKIPPED+=("$name (not built: $BIN/$name)")
    banner "$name: skipped, $BIN/$name not found"
    continue
  fi
  if run "$name" "$BIN/$name" --benchmark_min_time="$MIN_TIME" --benchmark_out="$OUT/$name.json" \
    --benchmark_out_format=json; then
    SUMMARY+=("$name (mean per iteration; Google Benchmark, min time $MIN_TIME s):")
    while IFS= read -r line; do SUMMARY+=("$line"); done < <(gbench_summary "$OUT/$name.json")
    while IFS= read -r line; do SUMMARY+=("  $line"); done < <(grep -E '^(ratio|rotor sample)' "$OUT/$name.txt")
  fi
done

# --- monitor_bench (a plain command) ---------------------------------------------------------------------
if [[ -x "$BIN/monitor_bench" ]]; then
  if run monitor_bench "$BIN/monitor_bench" --minutes "$MONITOR_MINUTES" --dir "$OUT"; then
    SUMMARY+=("monitor_bench ($MONITOR_MINUTES simulated minutes at 12 kHz):")
    while IFS= read -r line; do SUMMARY+=("  $line"); done < <(grep -E '^(CPU per step|baseline|wall time)' "$OUT/monitor_bench.txt")
  fi
  rm -f "$OUT/monitor_bench_log.h5"
else
  SKIPPED+=("monitor_bench (not built: $BIN/monitor_bench)")
  banner "monitor_bench: skipped, $BIN/monitor_bench not found"
fi

# --- monitor_feed_bench (a plain command: the real amb-monitor fed every stream over DDS at 12 kHz) ---------
if [[ -x "$BIN/monitor_feed_bench" && -x "$BIN/amb-monitor" ]]; then
  # CPU and VmRSS sampled every 10 s (every 5 s for runs under a minute, so that there are windows to take
  # a median of). `timeout 600` of run() would cut a 10-minute run: give it the time it needs.
  feed_sample=10
  [[ ${FEED_SECONDS%.*} -lt 60 ]] && feed_sample=5
  banner "monitor_feed_bench: $BIN/monitor_feed_bench --seconds $FEED_SECONDS --sample-s $feed_sample"
  t0=$(date +%s)
  timeout $((${FEED_SECONDS%.*} * 2 + 300)) "$BIN/monitor_feed_bench" --monitor "$BIN/amb-monitor" \
    --seconds "$FEED_SECONDS" --sample-s "$feed_sample" --json "$OUT/monitor_feed_bench.json" 2>&1 |
    tee "$OUT/monitor_feed_bench.txt"
  rc=${PIPESTATUS[0]}
  echo "(monitor_feed_bench: exit status $rc, $(($(date +%s) - t0)) s)"
  if [[ $rc -eq 0 ]]; then
    SUMMARY+=("monitor_feed_bench (amb-monitor over DDS, every stream at 12 kHz, $FEED_SECONDS s):")
    while IFS= read -r line; do SUMMARY+=("  $line"); done < <(grep -E '^(mode|monitor CPU|baseline CPU|CPU per step|target|monitor VmRSS MiB:  start|records)' "$OUT/monitor_feed_bench.txt")
  else
    FAILED+=("monitor_feed_bench (exit status $rc)")
  fi
else
  SKIPPED+=("monitor_feed_bench (not built: $BIN/monitor_feed_bench and $BIN/amb-monitor)")
  banner "monitor_feed_bench: skipped, $BIN/monitor_feed_bench or $BIN/amb-monitor not found"
fi

# --- DDS Security: keys for the secured cases (hop bench in domain 77, the lockstep demo in 10/11) ---------
"$ROOT/tools/amb_pki.sh" "$OUT/pki_hop" --force --shore-domain 76 --subsea-domain 77 > /dev/null &&
  "$ROOT/tools/amb_pki.sh" "$OUT/pki_demo" --force > /dev/null || FAILED+=("amb pki for the secured cases")

# --- dds_hop_bench ----------------------------------------------------------------------------------------
if [[ -x "$BIN/dds_hop_bench" ]]; then
  if run dds_hop_bench "$BIN/dds_hop_bench" --json "$OUT/dds_hop_bench.json" --security-dir "$OUT/pki_hop"; then
    SUMMARY+=("dds_hop_bench (one-way latency = RTT/2, two processes; ratio to a UDP socket in the same run):")
    if [[ -x $PY ]]; then
      while IFS= read -r line; do SUMMARY+=("$line"); done < <("$PY" - "$OUT/dds_hop_bench.json" << 'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
order = ["udp_socket", "dds_realtime_builtin", "dds_lockstep_builtin", "dds_realtime_udp", "dds_lockstep_udp",
         "dds_realtime_udp_secure", "dds_lockstep_udp_secure"]
for name in sorted(d["cases"], key=lambda n: order.index(n) if n in order else len(order)):
    c = d["cases"][name]
    print(f"  {name:<22} median {c['one_way_median_us']:8.2f} us  p99 {c['one_way_p99_us']:8.2f} us"
          f"  x{c['ratio_median_vs_udp']:.2f} median, x{c['ratio_p99_vs_udp']:.2f} p99 vs udp_socket"
          + (f"  ({c['lost']} lost)" if c["lost"] else ""))
for plain in ["dds_realtime_udp", "dds_lockstep_udp"]:
    sec = plain + "_secure"
    if plain in d["cases"] and sec in d["cases"] and d["cases"][plain]["one_way_median_us"] > 0:
        p, q = d["cases"][plain], d["cases"][sec]
        print(f"  secured / unsecured ({plain}): x{q['one_way_median_us'] / p['one_way_median_us']:.2f} median,"
              f" x{q['one_way_p99_us'] / p['one_way_p99_us']:.2f} p99")
EOF
      )
    fi
  fi
else
  SKIPPED+=("dds_hop_bench (not built: $BIN/dds_hop_bench)")
  banner "dds_hop_bench: skipped, $BIN/dds_hop_bench not found"
fi

# --- link_accuracy_bench (a plain command: the real amb-link in realtime mode) ---------------------------
if [[ -x "$BIN/link_accuracy_bench" ]]; then
  if run link_accuracy_bench "$BIN/link_accuracy_bench" --json "$OUT/link_accuracy_bench.json"; then
    SUMMARY+=("link_accuracy_bench (realtime amb-link: |experienced - configured| delay, link CPU):")
    while IFS= read -r line; do SUMMARY+=("  $line"); done < <(grep -E ' \| ' "$OUT/link_accuracy_bench.txt")
  fi
else
  SKIPPED+=("link_accuracy_bench (not built: $BIN/link_accuracy_bench)")
  banner "link_accuracy_bench: skipped, $BIN/link_accuracy_bench not found"
fi

# --- udp_exchange_bench (a plain command: UdpBackend against amb-io-sim, a raw UDP round trip beside it) ------
if [[ -x "$BIN/udp_exchange_bench" && -x "$BIN/amb-io-sim" ]]; then
  if run udp_exchange_bench "$BIN/udp_exchange_bench" --json "$OUT/udp_exchange_bench.json"; then
    SUMMARY+=("udp_exchange_bench ([hardware] udp_io: step + measure against amb-io-sim vs a raw UDP round trip):")
    while IFS= read -r line; do SUMMARY+=("  $line"); done < <(grep -E '^(udp_io_exchange|raw_udp_rtt|ratio)' "$OUT/udp_exchange_bench.txt")
  fi
else
  SKIPPED+=("udp_exchange_bench (not built: $BIN/udp_exchange_bench and $BIN/amb-io-sim)")
  banner "udp_exchange_bench: skipped, $BIN/udp_exchange_bench or $BIN/amb-io-sim not found"
fi

# --- any other benchmark binary ---------------------------------------------------------------------------
for path in "$BIN"/*_bench; do
  [[ -x "$path" ]] || continue
  name=$(basename "$path")
  [[ " ${KNOWN[*]} " == *" $name "* ]] && continue
  if "$path" --help 2>&1 | grep -q benchmark_min_time; then
    run "$name" "$path" --benchmark_min_time="$MIN_TIME" --benchmark_out="$OUT/$name.json" --benchmark_out_format=json &&
      { SUMMARY+=("$name:"); while IFS= read -r line; do SUMMARY+=("$line"); done < <(gbench_summary "$OUT/$name.json"); }
  else
    run "$name" "$path" && SUMMARY+=("$name: ran (see its output above)")
  fi
done

# --- lockstep throughput ----------------------------------------------------------------------------------
missing=""
for b in amb-sim amb-run amb-rig amb-link amb-shore amb-monitor; do [[ -x "$BIN/$b" ]] || missing+=" $b"; done
if [[ -n "$missing" ]]; then
  SKIPPED+=("lockstep_throughput (not built:$missing)")
  banner "lockstep_throughput: skipped, not built:$missing"
elif run lockstep_throughput "$ROOT/bench/lockstep_throughput.sh" "$BUILD" --runs "$LOCKSTEP_RUNS" \
  --json "$OUT/lockstep_throughput.json" --security-dir "$OUT/pki_demo"; then
  SUMMARY+=("lockstep_throughput (beam demo, simulated s per wall s, median of $LOCKSTEP_RUNS):")
  while IFS= read -r line; do SUMMARY+=("$line"); done < <(grep -E '^  median:' "$OUT/lockstep_throughput.txt")
fi

# --- summary ----------------------------------------------------------------------------------------------
banner "summary ($(($(date +%s) - T_START)) s, $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
for line in "${SUMMARY[@]}"; do echo "$line"; done
for s in "${SKIPPED[@]}"; do echo "skipped: $s"; done
for f in "${FAILED[@]}"; do echo "FAILED: $f"; done
[[ -n "${OUT:-}" && "$OUT" != /tmp/amb_bench.* ]] && echo "figures (JSON, console output): $OUT"
[[ ${#FAILED[@]} -eq 0 ]]
