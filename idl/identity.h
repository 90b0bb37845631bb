// A participant's DDS Security identity: the certificate its Cyclone config gives it (the property
// dds.sec.auth.identity_certificate, which Cyclone merges into the participant from the config's
// <Security> section), and that certificate's subject and expiry. An unsecured participant has none.
#pragma once

#include <cstdint>
#include <string>

#include "gait/status.h"
#include "idl/dds.h"

namespace gaitopt::wire {

struct Identity {
  std::string subject;  // RFC 2253, e.g. "CN=sim,OU=sim,O=gaitopt-lab"
  std::int64_t not_after_unix_ms = 0;
};

// The identity certificate property of this participant as Cyclone holds it ("file:PATH" or
// "data:,PEM"); empty when the participant is not secured.
std::string IdentityCertificateProperty(const Participant& participant);

// The subject and expiry of the PEM certificate a property value names; InvalidArgument naming the
// problem when it cannot be read or parsed.
Result<Identity> ReadIdentity(const std::string& certificate_property);

// The common name (CN) of an RFC 2253 subject; empty when it has none.
std::string CommonName(const std::string& subject);

}  // namespace gaitopt::wire
