#!/usr/bin/env bash
# Rig, link and shore on three "hosts": three network namespaces joined by veth pairs, discovery by unicast
# initial peers only (configs/deploy/netns_beam.toml), UDP only (no shared memory), one amb-run --only per
# namespace, as on three machines. Passes when the monitor's summary.json says ok and stable.
#
#   ns amb_rig  10.200.1.1 <-veth-> 10.200.1.2  ns amb_link  10.200.2.1 <-veth-> 10.200.2.2  ns amb_shore
#                                   (amb-link and amb-monitor; forwards between the two /24s)
#
# Usage: netns_test.sh BIN_DIR [peers|discovery_server|secured]. "discovery_server": the same run with discovery
# through amb-discovery-server in the link namespace (10.200.1.2:11811) instead of initial peers. "secured":
# initial peers with DDS Security (`./amb pki` once, [dds] security_dir; each amb-run checks the identities it
# starts), and no sensor value of the run in plain text on the rig's veth (tcpdump).
# Exit 0 pass, 1 fail, 77 skip (no privilege to create namespaces).
# Only addresses inside the namespaces this script creates are used; nothing leaves them.
set -uo pipefail

BIN=${1:?usage: netns_test.sh BIN_DIR [peers|discovery_server|secured]}
DISCOVERY=${2:-peers}
BIN=$(readlink -f "$BIN")
ROOT=$(readlink -f "$(dirname "$0")/../..")
EXP=$ROOT/configs/deploy/netns_beam.toml
SUFFIX=$$
NS_RIG=amb_rig_$SUFFIX
NS_LINK=amb_link_$SUFFIX
NS_SHORE=amb_shore_$SUFFIX
OUT=$(mktemp -d /tmp/amb_netns_test.XXXXXX)
PIDS=()

case "$DISCOVERY" in peers | discovery_server | secured) ;; *) echo "netns_test: unknown mode $DISCOVERY"; exit 2 ;; esac
for b in amb-run amb-rig amb-link amb-shore amb-monitor $([ "$DISCOVERY" = discovery_server ] && echo amb-discovery-server); do
  [ -x "$BIN/$b" ] || { echo "netns_test: $BIN/$b not built"; exit 1; }
done

cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null; done
  # Deleting a namespace deletes the veth ends inside it (and with them their peers).
  for ns in "$NS_RIG" "$NS_LINK" "$NS_SHORE"; do ip netns del "$ns" 2>/dev/null; done
}
trap cleanup EXIT
trap 'exit 1' INT TERM

if ! command -v ip >/dev/null 2>&1; then
  echo "SKIP: the ip command (iproute2) is not installed"
  exit 77
fi
if ! ip netns add "$NS_RIG" 2>/dev/null; then
  echo "SKIP: 'ip netns add' failed: creating network namespaces needs root or CAP_SYS_ADMIN"
  exit 77
fi
set -e
ip netns add "$NS_LINK"
ip netns add "$NS_SHORE"
# veth pairs: rig <-> link, link <-> shore.
ip link add veth_r$SUFFIX netns "$NS_RIG" type veth peer name veth_lr$SUFFIX netns "$NS_LINK"
ip link add veth_s$SUFFIX netns "$NS_SHORE" type veth peer name veth_ls$SUFFIX netns "$NS_LINK"
ip -n "$NS_RIG" addr add 10.200.1.1/24 dev veth_r$SUFFIX
ip -n "$NS_LINK" addr add 10.200.1.2/24 dev veth_lr$SUFFIX
ip -n "$NS_LINK" addr add 10.200.2.1/24 dev veth_ls$SUFFIX
ip -n "$NS_SHORE" addr add 10.200.2.2/24 dev veth_s$SUFFIX
for pair in "$NS_RIG veth_r$SUFFIX" "$NS_LINK veth_lr$SUFFIX" "$NS_LINK veth_ls$SUFFIX" "$NS_SHORE veth_s$SUFFIX"; do
  set -- $pair
  # No multicast on the veths: unicast initial peers must suffice for discovery.
  ip -n "$1" link set dev "$2" multicast off up
done
for ns in "$NS_RIG" "$NS_LINK" "$NS_SHORE"; do ip -n "$ns" link set dev lo up; done
# The link namespace routes between the two subnets, so that the amb-run of each namespace reaches the
# processes of the others (process state and experiment control cross every namespace).
ip netns exec "$NS_LINK" sysctl -q -w net.ipv4.ip_forward=1
ip -n "$NS_RIG" route add 10.200.2.0/24 via 10.200.1.2
ip -n "$NS_SHORE" route add 10.200.1.0/24 via 10.200.2.1
ip -n "$NS_RIG" route get 10.200.2.2 >/dev/null
set +e

if [ "$DISCOVERY" = discovery_server ]; then
  # The same experiment with the peers replaced by the server (absolute paths: it lives in $OUT).
  sed -e "s#^rig_file = .*#rig_file = \"$ROOT/configs/rigs/beam.toml\"#" \
      -e "s#^qos_file = .*#qos_file = \"$ROOT/configs/dds/qos.xml\"#" \
      -e "s#^initial_peers = .*#discovery_server = \"10.200.1.2:11811\"#" \
      -e "s#^partition = .*#partition = \"amb-netns-ds\"#" "$EXP" >"$OUT/netns_beam_ds.toml"
  EXP=$OUT/netns_beam_ds.toml
  ip netns exec "$NS_LINK" "$BIN/amb-discovery-server" --listen 10.200.1.2 --port 11811 >"$OUT/discovery-server.log" 2>&1 &
  PIDS+=($!)
  SERVER=$!
  sleep 0.5
fi
if [ "$DISCOVERY" = secured ]; then
  "$ROOT/tools/amb_pki.sh" "$OUT/pki" >/dev/null || { echo "netns_test: amb pki failed"; exit 1; }
  sed -e "s#^rig_file = .*#rig_file = \"$ROOT/configs/rigs/beam.toml\"#" \
      -e "s#^qos_file = .*#qos_file = \"$ROOT/configs/dds/qos.xml\"#" \
      -e "s#^partition = .*#partition = \"amb-netns-secured\"\nsecurity_dir = \"$OUT/pki\"#" "$EXP" >"$OUT/netns_beam_secured.toml"
  EXP=$OUT/netns_beam_secured.toml
  ip netns exec "$NS_RIG" tcpdump -i veth_r$SUFFIX -U -w "$OUT/rig_veth.pcap" udp >"$OUT/tcpdump.log" 2>&1 &
  PIDS+=($!)
  CAPTURE=$!
  sleep 0.5
fi
echo "netns_test: discovery by $DISCOVERY"
echo "netns_test: namespaces $NS_RIG, $NS_LINK, $NS_SHORE up; run folders under $OUT"
ip netns exec "$NS_LINK" "$BIN/amb-run" "$EXP" --only link,monitor --out "$OUT/link" >"$OUT/amb-run-link.log" 2>&1 &
PIDS+=($!)
LINK_RUN=$!
ip netns exec "$NS_RIG" "$BIN/amb-run" "$EXP" --only rig --out "$OUT/rig" >"$OUT/amb-run-rig.log" 2>&1 &
PIDS+=($!)
RIG_RUN=$!
ip netns exec "$NS_SHORE" "$BIN/amb-run" "$EXP" --only shore --out "$OUT/shore" >"$OUT/amb-run-shore.log" 2>&1 &
PIDS+=($!)
SHORE_RUN=$!

wait "$LINK_RUN"; rc_link=$?
wait "$RIG_RUN"; rc_rig=$?
wait "$SHORE_RUN"; rc_shore=$?
PIDS=(${SERVER:-} ${CAPTURE:-})
echo "netns_test: amb-run exit status: link,monitor $rc_link, rig $rc_rig, shore $rc_shore"

fail=0
if [ "$rc_link" != 0 ] || [ "$rc_rig" != 0 ] || [ "$rc_shore" != 0 ]; then fail=1; fi
SUMMARY=$OUT/link/summary.json
if [ ! -f "$SUMMARY" ]; then
  echo "netns_test: no summary.json from the monitor"
  fail=1
else
  if ! /usr/bin/python3 - "$SUMMARY" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
print("netns_test: summary ok=%s stable=%s samples=%s loop_steps=%s" %
      (s.get("ok"), s.get("stable"), s.get("samples"), s.get("delay", {}).get("loop_steps")))
sys.exit(0 if s.get("ok") is True and s.get("stable") is True else 1)
EOF
  then fail=1; fi
fi
# Proof that the samples crossed the namespaces by UDP: packets through the rig's and the shore's veth
# (at 2 kHz for 1 s, thousands each way; discovery alone is a few dozen).
for pair in "$NS_RIG veth_r$SUFFIX" "$NS_SHORE veth_s$SUFFIX"; do
  set -- $pair
  rx=$(ip netns exec "$1" cat "/sys/class/net/$2/statistics/rx_packets")
  tx=$(ip netns exec "$1" cat "/sys/class/net/$2/statistics/tx_packets")
  echo "netns_test: $2 in $1: rx $rx packets, tx $tx packets"
  if [ "${rx:-0}" -lt 2000 ] || [ "${tx:-0}" -lt 2000 ]; then
    echo "netns_test: too few packets through $2: the samples did not cross the namespaces by UDP"
    fail=1
  fi
done
if [ "$DISCOVERY" = secured ]; then
  kill -INT "$CAPTURE"; wait "$CAPTURE" 2>/dev/null
  grep -q "DDS Security on" "$OUT/amb-run-rig.log" || { echo "netns_test: amb-run of the rig did not run secured"; fail=1; }
  # Sensor values of the run (the monitor's log) in the capture of the rig's veth: none may be plain text.
  if ! /usr/bin/python3 - "$OUT/rig_veth.pcap" "$OUT/link/log.h5" <<'EOF'
import sys, h5py, numpy as np
data = open(sys.argv[1], "rb").read()
v = h5py.File(sys.argv[2], "r")["sensor_subsea"]["sensor_V"][:500].ravel()
n = sum(1 for x in v if x != 0.0 and np.float64(x).tobytes() in data)
print(f"netns_test: {len(data)} bytes captured on the rig's veth, {n} of {len(v)} sensor values in plain text")
sys.exit(0 if n == 0 and len(data) > 100000 else 1)
EOF
  then fail=1; fi
fi
if [ "$fail" != 0 ]; then
  for f in "$OUT"/amb-run-*.log "$OUT"/*/amb-*.log; do
    [ -f "$f" ] || continue
    echo "----- $f (last 15 lines)"
    tail -n 15 "$f"
  done
  exit 1
fi
rm -rf "$OUT"
echo "netns_test: PASS (rig, link and shore in separate network namespaces, unicast discovery, UDP only)"
exit 0
