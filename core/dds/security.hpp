#pragma once
// DDS Security (the OMG DDS Security builtin plugins of Fast DDS 2.9): which files a participant loads and
// how they are checked before Fast DDS sees them.
//
//   ./amb pki DIR                                   (tools/amb_pki.sh: CA, governance, one identity each)
//   [dds] security_dir = "DIR"                      (the experiment: every process loads its own identity)
//   dds::SecurityFiles f = dds::load_security_files(dir, "rig");   // checked, or ConfigError naming the file
//   dds::apply_security(f, participant_qos);        // DDS:Auth:PKI-DH, DDS:Access:Permissions, AES-GCM-GMAC
//
// The layout of DIR (what `./amb pki` writes):
//   ca.pem                         identity CA and permissions CA (one CA)
//   governance.p7s                 the domain rules, S/MIME-signed by the CA
//   <identity>/cert.pem, key.pem   the identity's certificate (signed by the CA) and private key
//   <identity>/permissions.p7s     its grant, S/MIME-signed by the CA
//
// Fast DDS would refuse a bad file too, but only with "create_participant failed" after the process has
// started; these checks (OpenSSL) name the file and the reason first, so that nothing starts half-secured.
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <string>
#include <vector>

namespace amb::dds {

/// The identities `./amb pki` makes. A process's identity is the word after "amb-" of its participant name
/// ("amb-link-subsea" -> "link").
inline const std::vector<std::string>& security_identities() {
  static const std::vector<std::string> ids{"rig", "link", "shore", "monitor", "run", "recorder"};
  return ids;
}

struct SecurityFiles {
  std::string identity;  // "" = security off
  std::string identity_ca;
  std::string identity_certificate;
  std::string private_key;
  std::string permissions_ca;
  std::string governance;
  std::string permissions;
  // The DDS domains the grant names in <id> elements (empty when it uses ranges: Fast DDS checks those).
  std::vector<int> granted_domains;
  bool enabled() const { return !identity.empty(); }
};

/// The files of `identity` under `dir`, each checked with OpenSSL: present and readable; the CA and the
/// certificate PEM X.509 within their validity; the certificate signed by the CA; the private key the
/// certificate's; governance and permissions S/MIME documents whose signature verifies against the CA; the
/// permissions grant the certificate's subject and is within its validity. Throws amb::ConfigError naming the
/// file and what is wrong (every binary exits 2 on it). Not real-time safe.
SecurityFiles load_security_files(const std::string& dir, const std::string& identity);

/// Throws amb::ConfigError naming the permissions file when its grant does not name `domain` (the
/// experiment's `key`, e.g. "dds.subsea_domain"). Does nothing when security is off or the grant uses domain
/// ranges.
void check_domain_granted(const SecurityFiles& files, int domain, const std::string& key);

/// The identity of a participant name: "amb-rig" -> "rig", "amb-link-shore" -> "link". Throws
/// amb::ConfigError when the name does not start with "amb-" and one of security_identities().
std::string identity_of_participant(const std::string& participant_name);

/// Adds the builtin plugins' properties (authentication PKI-DH, access control Permissions, cryptography
/// AES-GCM-GMAC) with `files` to the participant's QoS. Does nothing when !files.enabled().
void apply_security(const SecurityFiles& files, eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace amb::dds
