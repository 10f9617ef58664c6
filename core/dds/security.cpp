#include "core/dds/security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>

#include "core/util/error.hpp"

namespace amb::dds {

namespace {

namespace fs = std::filesystem;

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Cert = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw ConfigError("dds.security_dir: " + file + ": " + what);
}

/// OpenSSL's reason for the last failure (and clears its queue).
std::string openssl_reason() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "no reason given";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return buf;
}

Bio open_file(const std::string& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) fail(file, "missing (make the files with `./amb pki DIR`)");
  Bio bio(BIO_new_file(file.c_str(), "r"));
  if (!bio) fail(file, "cannot be read (" + openssl_reason() + ")");
  return bio;
}

std::string format_time(const ASN1_TIME* t) {
  Bio mem(BIO_new(BIO_s_mem()));
  ASN1_TIME_print(mem.get(), t);
  char* data = nullptr;
  const long n = BIO_get_mem_data(mem.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

/// A PEM certificate within its validity.
Cert read_certificate(const std::string& file) {
  Bio bio = open_file(file);
  Cert cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) fail(file, "not a PEM X.509 certificate (" + openssl_reason() + ")");
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) <= 0)
    fail(file, "certificate expired on " + format_time(X509_get0_notAfter(cert.get())));
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) >= 0)
    fail(file, "certificate not valid before " + format_time(X509_get0_notBefore(cert.get())));
  return cert;
}

Store store_of(X509* ca) {
  Store store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca) != 1)
    throw std::runtime_error("X509_STORE: " + openssl_reason());
  // The CA signs the S/MIME documents itself: accept it for any purpose (the chain is what is checked).
  X509_STORE_set_purpose(store.get(), X509_PURPOSE_ANY);
  return store;
}

void verify_signed_by(X509* cert, X509* ca, const std::string& file, const std::string& ca_file) {
  Store store = store_of(ca);
  StoreCtx ctx(X509_STORE_CTX_new());
  if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr) != 1)
    throw std::runtime_error("X509_STORE_CTX: " + openssl_reason());
  if (X509_verify_cert(ctx.get()) != 1)
    fail(file, std::string("not signed by the CA ") + ca_file + " (" +
                   X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())) + ")");
}

/// The content of an S/MIME document whose signature verifies against `ca`.
std::string verified_document(const std::string& file, X509* ca, const std::string& ca_file) {
  Bio bio = open_file(file);
  BIO* content = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(bio.get(), &content));
  Bio content_owner(content);
  if (!p7) fail(file, "not an S/MIME signed document (" + openssl_reason() + ")");
  Store store = store_of(ca);
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1)
    fail(file, "signature does not verify against the CA " + ca_file + " (" + openssl_reason() + ")");
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string subject_rfc2253(X509* cert) {
  Bio mem(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(mem.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253 & ~ASN1_STRFLGS_ESC_MSB);
  char* data = nullptr;
  const long n = BIO_get_mem_data(mem.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string element_after(const std::string& xml, std::size_t from, const std::string& tag) {
  const std::string open = "<" + tag + ">", close = "</" + tag + ">";
  const auto a = xml.find(open, from);
  if (a == std::string::npos) return "";
  const auto b = xml.find(close, a);
  if (b == std::string::npos) return "";
  return xml.substr(a + open.size(), b - a - open.size());
}

/// The grant of `subject` in the permissions document, within its validity (DDS Security's
/// "YYYY-MM-DDThh:mm:ss" in UTC, compared as text); returns the domain ids its rules name.
std::vector<int> check_grant(const std::string& xml, const std::string& subject, const std::string& file) {
  const auto at = xml.find("<subject_name>" + subject + "</subject_name>");
  if (at == std::string::npos)
    fail(file, "grants nothing to \"" + subject + "\" (the certificate's subject)");
  const std::string not_before = element_after(xml, at, "not_before").substr(0, 19);
  const std::string not_after = element_after(xml, at, "not_after").substr(0, 19);
  char now[32];
  const std::time_t t = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&t, &utc);
  std::strftime(now, sizeof now, "%Y-%m-%dT%H:%M:%S", &utc);
  if (not_before.size() != 19 || not_after.size() != 19)
    fail(file, "the grant of \"" + subject + "\" has no validity <not_before>/<not_after>");
  if (std::string(now) < not_before) fail(file, "the grant is not valid before " + not_before + " UTC");
  if (std::string(now) > not_after) fail(file, "the grant expired at " + not_after + " UTC");
  const auto end = xml.find("</grant>", at);
  const std::string grant = xml.substr(at, end == std::string::npos ? std::string::npos : end - at);
  std::vector<int> domains;
  if (grant.find("<id_range>") != std::string::npos) return domains;
  for (auto pos = grant.find("<id>"); pos != std::string::npos; pos = grant.find("<id>", pos + 4)) {
    const int d = std::atoi(element_after(grant, pos, "id").c_str());
    if (std::find(domains.begin(), domains.end(), d) == domains.end()) domains.push_back(d);
  }
  return domains;
}

}  // namespace

std::string identity_of_participant(const std::string& participant_name) {
  if (participant_name.rfind("amb-", 0) == 0) {
    const std::string rest = participant_name.substr(4);
    const std::string id = rest.substr(0, rest.find('-'));
    for (const std::string& known : security_identities()) {
      if (id == known) return id;
    }
  }
  throw ConfigError("dds.security_dir: participant \"" + participant_name +
                    "\" has no identity (one of rig, link, "
                    "shore, monitor, run, recorder)");
}

SecurityFiles load_security_files(const std::string& dir, const std::string& identity) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(dir, "not a directory (make it with `./amb pki " + dir + "`)");
  SecurityFiles f;
  f.identity = identity;
  const fs::path d(dir);
  f.identity_ca = (d / "ca.pem").string();
  f.permissions_ca = f.identity_ca;
  f.governance = (d / "governance.p7s").string();
  f.identity_certificate = (d / identity / "cert.pem").string();
  f.private_key = (d / identity / "key.pem").string();
  f.permissions = (d / identity / "permissions.p7s").string();

  Cert ca = read_certificate(f.identity_ca);
  Cert cert = read_certificate(f.identity_certificate);
  verify_signed_by(cert.get(), ca.get(), f.identity_certificate, f.identity_ca);
  {
    Bio bio = open_file(f.private_key);
    Key key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) fail(f.private_key, "not a PEM private key (" + openssl_reason() + ")");
    if (X509_check_private_key(cert.get(), key.get()) != 1)
      fail(f.private_key, "is not the key of " + f.identity_certificate);
  }
  verified_document(f.governance, ca.get(), f.permissions_ca);
  f.granted_domains = check_grant(verified_document(f.permissions, ca.get(), f.permissions_ca),
                                  subject_rfc2253(cert.get()), f.permissions);
  return f;
}

void check_domain_granted(const SecurityFiles& files, int domain, const std::string& key) {
  if (!files.enabled() || files.granted_domains.empty()) return;
  const auto& g = files.granted_domains;
  if (std::find(g.begin(), g.end(), domain) != g.end()) return;
  std::string list;
  for (int d : g) list += (list.empty() ? "" : ", ") + std::to_string(d);
  fail(files.permissions, "grants domain(s) " + list + ", not " + key + " = " + std::to_string(domain) +
                              " (make the keys for the experiment's domains: ./amb pki DIR --shore-domain N "
                              "--subsea-domain M)");
}

void apply_security(const SecurityFiles& files, eprosima::fastdds::dds::DomainParticipantQos& qos) {
  if (!files.enabled()) return;
  auto& p = qos.properties().properties();
  const auto add = [&p](const std::string& name, const std::string& value) { p.emplace_back(name, value); };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + files.identity_ca);
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + files.identity_certificate);
  add("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + files.private_key);
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", "file://" + files.permissions_ca);
  add("dds.sec.access.builtin.Access-Permissions.governance", "file://" + files.governance);
  add("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + files.permissions);
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace amb::dds
