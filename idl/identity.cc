#include "idl/identity.h"

#include <openssl/asn1.h>
#include <openssl/bio.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

namespace gaitopt::wire {
namespace {

constexpr const char* kIdentityCertificate = "dds.sec.auth.identity_certificate";

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Certificate = std::unique_ptr<X509, Deleter<X509, X509_free>>;

}  // namespace

std::string IdentityCertificateProperty(const Participant& participant) {
  // The participant's own entry in the built-in participant topic carries its QoS as Cyclone completed
  // it, the security properties from the config included. It is there once the participant exists.
  dds_guid_t self{};
  if (dds_get_guid(participant.get(), &self) < 0) return "";
  Entity reader(dds_create_reader(participant.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr));
  if (reader.get() < 0) return "";
  for (int attempt = 0; attempt < 20; ++attempt) {
    constexpr int kMax = 64;
    void* samples[kMax] = {};
    dds_sample_info_t infos[kMax];
    const dds_return_t count = dds_read(reader.get(), samples, infos, kMax, kMax);
    std::string value;
    bool found = false;
    for (dds_return_t i = 0; i < count; ++i) {
      const auto* entry = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      if (!infos[i].valid_data || std::memcmp(&entry->key, &self, sizeof self) != 0) continue;
      found = true;
      char* property = nullptr;
      if (entry->qos != nullptr && dds_qget_prop(entry->qos, kIdentityCertificate, &property)) {
        value = property;
        dds_free(property);
      }
    }
    if (count > 0) (void)dds_return_loan(reader.get(), samples, count);
    if (found) return value;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return "";
}

Result<Identity> ReadIdentity(const std::string& certificate_property) {
  std::string pem;
  if (certificate_property.rfind("file:", 0) == 0) {
    const std::string path = certificate_property.substr(5);
    std::ifstream file(path, std::ios::binary);
    if (!file) return Status::InvalidArgument("cannot read the identity certificate " + path);
    std::ostringstream text;
    text << file.rdbuf();
    pem = text.str();
  } else if (certificate_property.rfind("data:,", 0) == 0) {
    pem = certificate_property.substr(6);
  } else {
    return Status::InvalidArgument("the identity certificate '" + certificate_property.substr(0, 64) +
                                   "' is neither file: nor data:,");
  }
  Bio in(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  Certificate certificate(in ? PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!certificate) return Status::InvalidArgument("the identity certificate is not a PEM X.509 certificate");
  Bio out(BIO_new(BIO_s_mem()));
  if (!out || X509_NAME_print_ex(out.get(), X509_get_subject_name(certificate.get()), 0, XN_FLAG_RFC2253) < 0)
    return Status::Internal("cannot print the identity certificate's subject");
  char* text = nullptr;
  const long length = BIO_get_mem_data(out.get(), &text);
  Identity identity;
  identity.subject.assign(text, static_cast<std::size_t>(length));
  std::tm expiry{};
  if (ASN1_TIME_to_tm(X509_get0_notAfter(certificate.get()), &expiry) != 1)
    return Status::InvalidArgument("the identity certificate's expiry cannot be read");
  identity.not_after_unix_ms = static_cast<std::int64_t>(timegm(&expiry)) * 1000;
  return identity;
}

std::string CommonName(const std::string& subject) {
  // RFC 2253 separates attributes with unescaped commas; a CN holding an escaped comma keeps it.
  std::size_t at = 0;
  while (at < subject.size()) {
    std::size_t end = at;
    while (end < subject.size() && subject[end] != ',') end += subject[end] == '\\' ? 2 : 1;
    if (subject.compare(at, 3, "CN=") == 0) return subject.substr(at + 3, std::min(end, subject.size()) - at - 3);
    at = end + 1;
  }
  return "";
}

}  // namespace gaitopt::wire
