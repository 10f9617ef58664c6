#!/usr/bin/env bash
# ./amb pki DIR [--force] [--shore-domain N] [--subsea-domain N] [--days N]
#
# Makes everything DDS Security needs for one installation, with openssl:
#   DIR/ca.pem, DIR/ca.key                  the certificate authority (identity CA and permissions CA)
#   DIR/governance.xml, governance.p7s      the domain rules, S/MIME-signed by the CA
#   DIR/<identity>/cert.pem, key.pem        an identity certificate (signed by the CA) and its private key
#   DIR/<identity>/permissions.xml, .p7s    what that identity may publish and subscribe, signed by the CA
# for the identities rig, link, shore, monitor, run (amb-run) and recorder (a read-only tool of the logs).
#
# Permissions are default deny; the grants are the DDS topic table of docs/architecture.md section 3:
#   subsea domain: only link publishes amb_command, only rig publishes amb_sensor;
#   shore domain:  only shore publishes amb_command, only link publishes amb_sensor;
#   only run publishes amb_experiment_control; monitor and recorder touch neither amb_sensor nor amb_command.
# A permissions grant names the domains, so the domains are given here (the experiment's [dds] domains).
# An existing DIR is refused unless --force (which replaces everything in it, the CA included).
set -euo pipefail

usage() {
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
}

DIR=""
FORCE=0
SHORE=10
SUBSEA=11
DAYS=3650
while [ $# -gt 0 ]; do
  case "$1" in
    --force) FORCE=1 ;;
    --shore-domain) SHORE=${2:?--shore-domain needs a value}; shift ;;
    --subsea-domain) SUBSEA=${2:?--subsea-domain needs a value}; shift ;;
    --days) DAYS=${2:?--days needs a value}; shift ;;
    -h | --help) usage; exit 0 ;;
    -*) echo "amb pki: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    *)
      [ -z "$DIR" ] || { echo "amb pki: one DIR only (got '$DIR' and '$1')" >&2; exit 2; }
      DIR=$1
      ;;
  esac
  shift
done
[ -n "$DIR" ] || { echo "amb pki: DIR is required" >&2; usage >&2; exit 2; }
for v in SHORE SUBSEA; do
  val=${!v}
  [[ "$val" =~ ^[0-9]+$ ]] && [ "$val" -le 232 ] || { echo "amb pki: --${v,,}-domain = '$val': must be an integer in [0, 232]" >&2; exit 2; }
done
[ "$SHORE" != "$SUBSEA" ] || { echo "amb pki: --subsea-domain = $SUBSEA: must differ from --shore-domain" >&2; exit 2; }
[[ "$DAYS" =~ ^-?[0-9]+$ ]] && [ "$DAYS" -ne 0 ] || { echo "amb pki: --days = '$DAYS': must be a non-zero integer" >&2; exit 2; }
command -v openssl >/dev/null || { echo "amb pki: openssl not found (./amb setup installs it)" >&2; exit 2; }
if [ -e "$DIR" ] && [ -n "$(ls -A "$DIR" 2>/dev/null)" ]; then
  if [ "$FORCE" -ne 1 ]; then
    echo "amb pki: $DIR exists and is not empty; refusing to overwrite (use --force to replace it)" >&2
    exit 2
  fi
  rm -rf "${DIR:?}"/ca.pem "${DIR:?}"/ca.key "${DIR:?}"/ca.srl "${DIR:?}"/governance.* \
    "${DIR:?}"/{rig,link,shore,monitor,run,recorder}
fi
mkdir -p "$DIR"
DIR=$(cd "$DIR" && pwd)
umask 077

# Times in the permissions documents (UTC, the format of the DDS Security XML schema).
NOT_BEFORE=$(date -u +%Y-%m-%dT%H:%M:%S)
NOT_AFTER=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)
SUBJECT_O="amb"

# The CA: ECDSA P-256 (the curve DDS:Auth:PKI-DH signs with).
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
  -keyout "$DIR/ca.key" -out "$DIR/ca.pem" -days "$((DAYS > 0 ? DAYS : 1))" \
  -subj "/O=$SUBJECT_O/CN=amb CA" -addext "basicConstraints=critical,CA:TRUE" 2>/dev/null

sign_document() {  # file.xml -> file.p7s, S/MIME signed by the CA (as DDS:Access:Permissions reads it)
  openssl smime -sign -text -in "$1" -out "${1%.xml}.p7s" -signer "$DIR/ca.pem" -inkey "$DIR/ca.key"
}

# Governance: one document for both domains. Nobody unauthenticated joins; discovery and liveliness are
# encrypted; every topic is access-controlled, its submessages and payloads encrypted (AES-GCM); each RTPS
# message is signed (GMAC), so that no part of a message (timestamps, destinations) can be forged.
cat >"$DIR/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id>$SHORE</id><id>$SUBSEA</id></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign_document "$DIR/governance.xml"

# One <allow_rule> of a grant: domain, then "pub:topic,topic" and "sub:topic,topic".
rule() {
  local domain=$1 pub=$2 sub=$3 t
  echo "      <allow_rule>"
  echo "        <domains><id>$domain</id></domains>"
  if [ -n "$pub" ]; then
    echo "        <publish><topics>"
    for t in ${pub//,/ }; do echo "          <topic>$t</topic>"; done
    echo "        </topics><partitions><partition>*</partition></partitions></publish>"
  fi
  if [ -n "$sub" ]; then
    echo "        <subscribe><topics>"
    for t in ${sub//,/ }; do echo "          <topic>$t</topic>"; done
    echo "        </topics><partitions><partition>*</partition></partitions></subscribe>"
  fi
  echo "      </allow_rule>"
}

rules_of() {
  case "$1" in
    rig)
      rule "$SUBSEA" amb_sensor,amb_rig_log,amb_rig_status,amb_process_state amb_command,amb_experiment_control ;;
    link)
      rule "$SUBSEA" amb_command,amb_process_state amb_sensor,amb_experiment_control
      rule "$SHORE" amb_sensor,amb_link_log,amb_link_stats,amb_process_state amb_command,amb_experiment_control ;;
    shore)
      rule "$SHORE" amb_command,amb_shore_log,amb_controller_status,amb_process_state \
        amb_sensor,amb_link_stats,amb_experiment_control ;;
    monitor)
      rule "$SUBSEA" amb_process_state amb_rig_log,amb_rig_status,amb_experiment_control
      rule "$SHORE" amb_process_state amb_shore_log,amb_link_log,amb_controller_status,amb_link_stats,amb_experiment_control ;;
    run)
      rule "$SUBSEA" amb_experiment_control amb_process_state
      rule "$SHORE" amb_experiment_control amb_process_state ;;
    recorder)
      rule "$SUBSEA" "" amb_rig_log,amb_rig_status
      rule "$SHORE" "" amb_shore_log,amb_link_log,amb_controller_status,amb_link_stats ;;
  esac
}

for id in rig link shore monitor run recorder; do
  mkdir -p "$DIR/$id"
  openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -keyout "$DIR/$id/key.pem" -out "$DIR/$id/cert.csr" -subj "/O=$SUBJECT_O/CN=amb-$id" 2>/dev/null
  openssl x509 -req -in "$DIR/$id/cert.csr" -CA "$DIR/ca.pem" -CAkey "$DIR/ca.key" -CAcreateserial \
    -sha256 -days "$DAYS" -out "$DIR/$id/cert.pem" 2>/dev/null
  rm -f "$DIR/$id/cert.csr"
  subject=$(openssl x509 -in "$DIR/$id/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="amb-$id">
      <subject_name>$subject</subject_name>
      <validity><not_before>$NOT_BEFORE</not_before><not_after>$NOT_AFTER</not_after></validity>
EOF
    rules_of "$id"
    cat <<EOF
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$DIR/$id/permissions.xml"
  sign_document "$DIR/$id/permissions.xml"
done
rm -f "$DIR/ca.srl"
chmod 644 "$DIR"/ca.pem "$DIR"/governance.* "$DIR"/*/cert.pem "$DIR"/*/permissions.*
echo "amb pki: CA, governance and identities rig link shore monitor run recorder in $DIR" \
  "(domains: shore $SHORE, subsea $SUBSEA; valid $DAYS days)"
echo "amb pki: use it with   [dds] security_dir = \"$DIR\""
