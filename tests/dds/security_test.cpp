// core/dds/security.hpp without a DDS run: which identity a participant name is, what a bad folder gives,
// and that a folder of `./amb pki` passes every check and turns into the builtin plugins' properties. The
// refusals of bad files (expired, foreign, tampered, missing) are tests/integration/security_config_test.sh.
#include "core/dds/security.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/util/error.hpp"

namespace amb::dds {
namespace {

TEST(Security, TheIdentityIsTheWordAfterAmbOfTheParticipantName) {
  EXPECT_EQ(identity_of_participant("amb-rig"), "rig");
  EXPECT_EQ(identity_of_participant("amb-link-subsea"), "link");
  EXPECT_EQ(identity_of_participant("amb-link-shore"), "link");
  EXPECT_EQ(identity_of_participant("amb-monitor-shore"), "monitor");
  EXPECT_EQ(identity_of_participant("amb-run-subsea"), "run");
  EXPECT_EQ(identity_of_participant("amb-shore"), "shore");
  EXPECT_THROW(identity_of_participant("link-peer-under-test"), ConfigError);
  EXPECT_THROW(identity_of_participant("amb-rogue"), ConfigError);
}

TEST(Security, AMissingFolderIsAConfigErrorNamingIt) {
  try {
    load_security_files("/nonexistent/amb-keys", "rig");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/amb-keys"), std::string::npos) << e.what();
  }
}

TEST(Security, AFolderOfAmbPkiPassesAndBecomesThePluginProperties) {
  const std::string dir = "/tmp/amb_security_test_" + std::to_string(getpid());
  ASSERT_EQ(std::system(("tools/amb_pki.sh " + dir + " >/dev/null").c_str()), 0);  // tests run from the top
  const SecurityFiles f = load_security_files(dir, "shore");
  EXPECT_TRUE(f.enabled());
  EXPECT_EQ(f.identity_certificate, dir + "/shore/cert.pem");
  eprosima::fastdds::dds::DomainParticipantQos qos;
  apply_security(f, qos);
  const auto* auth =
      eprosima::fastrtps::rtps::PropertyPolicyHelper::find_property(qos.properties(), "dds.sec.auth.plugin");
  ASSERT_NE(auth, nullptr);
  EXPECT_EQ(*auth, "builtin.PKI-DH");
  const auto* perm = eprosima::fastrtps::rtps::PropertyPolicyHelper::find_property(
      qos.properties(), "dds.sec.access.builtin.Access-Permissions.permissions");
  ASSERT_NE(perm, nullptr);
  EXPECT_EQ(*perm, "file://" + dir + "/shore/permissions.p7s");
  eprosima::fastdds::dds::DomainParticipantQos off;
  const std::size_t before = off.properties().properties().size();
  apply_security(SecurityFiles{}, off);
  EXPECT_EQ(off.properties().properties().size(), before);
  EXPECT_EQ(
      eprosima::fastrtps::rtps::PropertyPolicyHelper::find_property(off.properties(), "dds.sec.auth.plugin"),
      nullptr);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace amb::dds
