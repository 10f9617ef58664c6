#!/usr/bin/env bash
# [hardware] kind = "udp_io" across two network namespaces: amb-io-sim, the board, alone in one; amb-run with
# amb-rig, amb-link, amb-shore and amb-monitor in the other (their DDS traffic on that namespace's loopback),
# joined by a veth pair as a board beside a rig is joined by its point-to-point cable. Passes when the beam
# is levitated through the board (summary stable; ok, or exit 3 when this host did not sustain 2 kHz) and the
# frames crossed the veth (at least one each way per sample).
#
#   ns amb_hwb  10.201.1.1 (amb-io-sim)  <-veth->  10.201.1.2 (amb-run: rig, link, shore, monitor)  ns amb_hwr
#
# Exit 0 pass, 1 fail, 77 skip (no privilege to create namespaces). Only addresses inside the namespaces this
# script creates are used; nothing leaves them.
set -uo pipefail
source "$(dirname "$0")/lib.sh"
BIN=$(readlink -f "${1:?usage: hardware_netns_test.sh BIN_DIR}")
SUFFIX=$$
NS_BOARD=amb_hwb_$SUFFIX
NS_RIG=amb_hwr_$SUFFIX
OUT=$(mktemp -d /tmp/amb_hw_netns.XXXXXX)
BOARD_PID=
cleanup() {
  [ -n "$BOARD_PID" ] && kill "$BOARD_PID" 2>/dev/null && wait "$BOARD_PID" 2>/dev/null
  ip netns del "$NS_BOARD" 2>/dev/null
  ip netns del "$NS_RIG" 2>/dev/null
}
trap cleanup EXIT
trap 'exit 1' INT TERM
command -v ip >/dev/null 2>&1 || { echo "SKIP: the ip command (iproute2) is not installed"; exit 77; }
if ! ip netns add "$NS_BOARD" 2>/dev/null; then
  echo "SKIP: 'ip netns add' failed: creating network namespaces needs root or CAP_SYS_ADMIN"
  exit 77
fi
set -e
ip netns add "$NS_RIG"
ip link add vhb$SUFFIX netns "$NS_BOARD" type veth peer name vhr$SUFFIX netns "$NS_RIG"
ip -n "$NS_BOARD" addr add 10.201.1.1/24 dev vhb$SUFFIX
ip -n "$NS_RIG" addr add 10.201.1.2/24 dev vhr$SUFFIX
ip -n "$NS_BOARD" link set dev vhb$SUFFIX up
ip -n "$NS_RIG" link set dev vhr$SUFFIX up
ip -n "$NS_BOARD" link set dev lo up
ip -n "$NS_RIG" link set dev lo up
set +e
# The experiment with the board across the veth, started by hand in its namespace (io_sim.start = false),
# and DDS by unicast on the rig namespace's loopback.
sed -e "s#^board = .*#board = \"10.201.1.1:47100\"#" \
    -e "s#^rig_file = .*#rig_file = \"$ROOT/configs/rigs/beam.toml\"#" \
    -e "s#^\[hardware.io_sim\]#[hardware.io_sim]\nstart = false\nlisten = \"10.201.1.1:47100\"#" \
    -e "s#^subsea_domain = .*#subsea_domain = 45\ninitial_peers = [\"127.0.0.1\"]#" \
    "$CFG/beam_hil_short.toml" >"$OUT/hil_netns.toml"
ip netns exec "$NS_BOARD" "$BIN/amb-io-sim" --config "$OUT/hil_netns.toml" --out "$OUT/board" >"$OUT/amb-io-sim.log" 2>&1 &
BOARD_PID=$!
sleep 0.5
ip netns exec "$NS_RIG" "$BIN/amb-run" "$OUT/hil_netns.toml" --out "$OUT/run" >"$OUT/run.log" 2>&1
RC=$?
kill "$BOARD_PID"; wait "$BOARD_PID"; BOARD_PID=
show() { cat "$OUT/run.log" "$OUT/amb-io-sim.log"; for f in "$OUT"/run/*.log; do echo "----- $f"; tail -n 15 "$f"; done; }
[ "$RC" = 0 ] || [ "$RC" = 3 ] || { show; fail "amb-run exited $RC"; }
S=$OUT/run/summary.json
[ "$(json_get "$S" "['stable']")" = True ] || { show; fail "beam not stable through the board across namespaces"; }
[ "$RC" = 3 ] || [ "$(json_get "$S" "['ok']")" = True ] || { show; fail "exit 0 but summary not ok"; }
rx=$(ip netns exec "$NS_BOARD" cat "/sys/class/net/vhb$SUFFIX/statistics/rx_packets")
tx=$(ip netns exec "$NS_BOARD" cat "/sys/class/net/vhb$SUFFIX/statistics/tx_packets")
echo "board veth: rx $rx, tx $tx packets; board $(tr -d ' \n' <"$OUT/board/io_sim.json")"
[ "${rx:-0}" -ge 4000 ] && [ "${tx:-0}" -ge 4000 ] || { show; fail "the frames did not cross the veth (rx $rx, tx $tx)"; }
grep -q "listening on 10.201.1.1:47100" "$OUT/amb-io-sim.log" || { show; fail "amb-io-sim not on the veth address"; }
echo "hardware netns: PASS (the board in $NS_BOARD, the rig and the rest in $NS_RIG)"
rm -rf "$OUT"
exit 0
