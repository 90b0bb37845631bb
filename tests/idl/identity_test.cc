// The DDS Security identity a participant runs as: its certificate property as Cyclone holds it, and the
// subject and expiry read from the certificate, checked against the openssl command line's own reading.
#include "idl/identity.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace gaitopt::wire {
namespace {

namespace fs = std::filesystem;

// Runs a shell command; its stdout without the trailing newline.
std::string Shell(const std::string& command) {
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return out;
  std::array<char, 512> buffer{};
  while (fgets(buffer.data(), buffer.size(), pipe) != nullptr) out += buffer.data();
  pclose(pipe);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

class IdentityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gaitopt-identity-" + std::to_string(getpid()));
    fs::create_directories(dir_);
    cert_ = (dir_ / "cert.pem").string();
    ASSERT_EQ(std::system(("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 30 "
                           "-subj '/O=gaitopt-lab/OU=sim/CN=sim-a' -keyout " + (dir_ / "key.pem").string() +
                           " -out " + cert_ + " 2> /dev/null")
                              .c_str()),
              0);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string cert_;
};

TEST_F(IdentityTest, SubjectAndExpiryAreOpensslsReading) {
  Result<Identity> identity = ReadIdentity("file:" + cert_);
  ASSERT_TRUE(identity.ok()) << identity.message();
  // openssl prints "subject=CN = ..." by default; RFC 2253 is the order and form DDS permissions use.
  EXPECT_EQ("subject=" + identity->subject, Shell("openssl x509 -noout -subject -nameopt RFC2253 -in " + cert_));
  EXPECT_EQ(identity->subject, "CN=sim-a,OU=sim,O=gaitopt-lab");
  const std::string expiry_s = Shell("date -u -d \"$(openssl x509 -noout -enddate -in " + cert_ + " | cut -d= -f2)\" +%s");
  EXPECT_EQ(identity->not_after_unix_ms, std::stoll(expiry_s) * 1000);
}

TEST_F(IdentityTest, InlineCertificatesAreReadToo) {
  std::ifstream file(cert_);
  std::stringstream pem;
  pem << file.rdbuf();
  Result<Identity> identity = ReadIdentity("data:," + pem.str());
  ASSERT_TRUE(identity.ok()) << identity.message();
  EXPECT_EQ(identity->subject, "CN=sim-a,OU=sim,O=gaitopt-lab");
}

TEST_F(IdentityTest, UnreadableCertificatesAreNamed) {
  EXPECT_NE(ReadIdentity("file:" + (dir_ / "absent.pem").string()).message().find("cannot read"), std::string::npos);
  EXPECT_NE(ReadIdentity("pkcs11:token=x").message().find("neither file: nor data:,"), std::string::npos);
  std::ofstream(dir_ / "junk.pem") << "-----BEGIN CERTIFICATE-----\nnot base64\n-----END CERTIFICATE-----\n";
  EXPECT_NE(ReadIdentity("file:" + (dir_ / "junk.pem").string()).message().find("not a PEM X.509"), std::string::npos);
}

TEST(CommonNameTest, FindsTheCnAttribute) {
  EXPECT_EQ(CommonName("CN=sim,OU=sim,O=gaitopt-lab"), "sim");
  EXPECT_EQ(CommonName("O=gaitopt-lab,CN=robot-7"), "robot-7");
  EXPECT_EQ(CommonName("O=a\\,CN=fake,CN=real"), "real");  // an escaped comma is not a separator
  EXPECT_EQ(CommonName("O=gaitopt-lab"), "");
  EXPECT_EQ(CommonName(""), "");
}

// DDS domain 124: this test's own.
TEST(IdentityPropertyTest, PlainParticipantsHaveNoneSecuredOnesTheirCertificate) {
  EXPECT_EQ(IdentityCertificateProperty(Participant(124, "file://" GAITOPT_SOURCE_DIR "/deploy/dds/loopback.xml")), "");
  const fs::path lab = fs::temp_directory_path() / ("gaitopt-identity-lab-" + std::to_string(getpid()));
  ASSERT_EQ(std::system((GAITOPT_SOURCE_DIR "/deploy/pki/make-lab-pki " + lab.string() + " > /dev/null").c_str()), 0);
  {
    // A process configures a domain once, so the secured participant gets a domain of its own.
    Participant secured(125, "file://" + (lab / "sim.xml").string());
    EXPECT_EQ(IdentityCertificateProperty(secured), "file:" + (lab / "sim" / "cert.pem").string());
  }
  fs::remove_all(lab);
}

}  // namespace
}  // namespace gaitopt::wire
