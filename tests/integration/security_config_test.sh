#!/usr/bin/env bash
# DDS Security's set-up: `./amb pki` refuses to overwrite; a missing, expired or wrongly signed file stops
# amb-run (and a process started by hand) with exit status 2 and a message naming the file, before any
# process starts; security with a discovery server is refused. No DDS run: a few seconds.
source "$(dirname "$0")/lib.sh"
BIN=$1
OUT=$(mktemp -d /tmp/amb_it_security_cfg.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
PKI=$ROOT/tools/amb_pki.sh

# The experiment's domains (beam_short_lockstep.toml: shore 40, subsea 41).
DOMAINS="--shore-domain 40 --subsea-domain 41"
"$PKI" "$OUT/pki" $DOMAINS >/dev/null || fail "amb pki failed"
for f in ca.pem governance.p7s {rig,link,shore,monitor,run,recorder}/{cert.pem,key.pem,permissions.p7s}; do
  [ -s "$OUT/pki/$f" ] || fail "amb pki made no $f"
done
openssl verify -CAfile "$OUT/pki/ca.pem" "$OUT/pki/rig/cert.pem" >/dev/null || fail "rig certificate not signed by the CA"
openssl smime -verify -text -in "$OUT/pki/rig/permissions.p7s" -CAfile "$OUT/pki/ca.pem" -out /dev/null 2>/dev/null ||
  fail "rig permissions not signed by the CA"
grep -q "<default>DENY</default>" "$OUT/pki/monitor/permissions.xml" || fail "permissions are not default deny"
grep -q "amb_command" "$OUT/pki/monitor/permissions.xml" && fail "the monitor is granted amb_command"
before=$(sha256sum "$OUT/pki/ca.pem")
"$PKI" "$OUT/pki" $DOMAINS >"$OUT/again.log" 2>&1
[ $? = 2 ] || fail "amb pki on an existing folder did not exit 2"
grep -q "refusing to overwrite" "$OUT/again.log" || fail "amb pki's refusal does not say why: $(cat "$OUT/again.log")"
[ "$(sha256sum "$OUT/pki/ca.pem")" = "$before" ] || fail "amb pki overwrote the CA without --force"
"$PKI" "$OUT/pki" --force $DOMAINS >/dev/null || fail "amb pki --force failed"
[ "$(sha256sum "$OUT/pki/ca.pem")" != "$before" ] || fail "amb pki --force kept the old CA"
"$PKI" "$OUT/other" $DOMAINS >/dev/null || fail "amb pki (second CA) failed"
"$PKI" "$OUT/default_domains" >/dev/null || fail "amb pki (default domains) failed"

# An experiment secured with folder $2.
config() {
  sed -e "s|^rig_file = .*|rig_file = \"$ROOT/configs/rigs/beam.toml\"|" \
    -e "s|^subsea_domain = .*|subsea_domain = 41\nsecurity_dir = \"$2\"${3:+\n$3}|" \
    "$CFG/beam_short_lockstep.toml" >"$OUT/$1.toml"
}
# expect_bad NAME WORD...: amb-run exits 2, its message holds every WORD, and no process was started.
expect_bad() {
  local name=$1
  shift
  "$BIN/amb-run" "$OUT/$name.toml" --out "$OUT/run_$name" >"$OUT/$name.log" 2>&1
  local rc=$?
  [ $rc = 2 ] || { cat "$OUT/$name.log"; fail "$name: amb-run exited $rc, not 2"; }
  for w in "$@"; do grep -qF -- "$w" "$OUT/$name.log" || { cat "$OUT/$name.log"; fail "$name: message lacks '$w'"; }; done
  ls "$OUT/run_$name"/amb-*.log >/dev/null 2>&1 && fail "$name: a process was started"
  echo "$name: exit 2, $(grep -m1 error "$OUT/$name.log" | sed 's/.*\] //')"
}

config no_dir "$OUT/nowhere"
expect_bad no_dir dds.security_dir "$OUT/nowhere" "not a directory"
config with_ds "$OUT/pki" 'discovery_server = "127.0.0.1:11811"'
expect_bad with_ds dds.security_dir discovery_server "Fast DDS 2.9"

cp -r "$OUT/pki" "$OUT/missing" && rm "$OUT/missing/rig/key.pem"
config missing "$OUT/missing"
expect_bad missing "$OUT/missing/rig/key.pem" missing

cp -r "$OUT/pki" "$OUT/expired"
openssl req -new -key "$OUT/expired/shore/key.pem" -subj "/O=amb/CN=amb-shore" -out "$OUT/shore.csr" 2>/dev/null
openssl x509 -req -in "$OUT/shore.csr" -CA "$OUT/expired/ca.pem" -CAkey "$OUT/expired/ca.key" -CAcreateserial \
  -days -1 -out "$OUT/expired/shore/cert.pem" 2>/dev/null || fail "cannot make an expired certificate"
config expired "$OUT/expired"
expect_bad expired "$OUT/expired/shore/cert.pem" "expired"

cp -r "$OUT/pki" "$OUT/foreign_cert" && cp "$OUT/other/link/"{cert,key}.pem "$OUT/foreign_cert/link/"
config foreign_cert "$OUT/foreign_cert"
expect_bad foreign_cert "$OUT/foreign_cert/link/cert.pem" "not signed by the CA"

cp -r "$OUT/pki" "$OUT/foreign_perm" && cp "$OUT/other/monitor/permissions.p7s" "$OUT/foreign_perm/monitor/"
config foreign_perm "$OUT/foreign_perm"
expect_bad foreign_perm "$OUT/foreign_perm/monitor/permissions.p7s" "signature does not verify"

cp -r "$OUT/pki" "$OUT/tampered"
sed -i 's|<topic>amb_rig_status</topic>|<topic>amb_command</topic>|' "$OUT/tampered/recorder/permissions.p7s"
sed -i 's|<topic>amb_process_state</topic>|<topic>amb_command</topic>|' "$OUT/tampered/run/permissions.p7s"
config tampered "$OUT/tampered"
expect_bad tampered "$OUT/tampered/run/permissions.p7s" "signature does not verify"

cp -r "$OUT/pki" "$OUT/wrong_key" && cp "$OUT/pki/link/key.pem" "$OUT/wrong_key/rig/key.pem"
config wrong_key "$OUT/wrong_key"
expect_bad wrong_key "$OUT/wrong_key/rig/key.pem" "is not the key of"

config wrong_domain "$OUT/default_domains"
expect_bad wrong_domain "$OUT/default_domains/rig/permissions.p7s" "not dds.subsea_domain = 41"

# A process started by hand checks its own identity too.
"$BIN/amb-rig" --config "$OUT/missing.toml" >"$OUT/rig_alone.log" 2>&1
rc=$?
[ $rc = 2 ] || { cat "$OUT/rig_alone.log"; fail "amb-rig with a missing key exited $rc, not 2"; }
grep -qF "$OUT/missing/rig/key.pem" "$OUT/rig_alone.log" || fail "amb-rig's message does not name the key"
echo "security set-up: refusals name the file, exit 2, nothing started"
exit 0
