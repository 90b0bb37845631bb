// Internal to idl/: decoding and encoding a generated struct with Cyclone's CDR stream functions, given
// its topic descriptor. DecodeSample and EncodeSample of each message family are built on these.
#pragma once

#include <dds/dds.h>

#include <string>
#include <string_view>

#include "gait/status.h"

namespace gaitopt::wire::detail {

// Validates bytes (encapsulation header and CDR) and deserialises them into *sample, which must be
// zero-initialised; on success the caller frees its contents with FreeDecoded.
Status DecodeCdr(std::string_view bytes, const dds_topic_descriptor_t* descriptor, void* sample);
// Frees what DecodeCdr allocated inside *sample (strings, sequences), not the struct itself.
void FreeDecoded(void* sample, const dds_topic_descriptor_t* descriptor);

// The sample as XCDR1 little-endian, behind its encapsulation header.
std::string EncodeCdr(const void* sample, const dds_topic_descriptor_t* descriptor);

// Decodes into the generated struct C and converts it with from_wire, freeing what Cyclone allocated.
template <typename C, typename Msg, typename FromWire>
Result<Msg> DecodeWith(std::string_view bytes, const dds_topic_descriptor_t* descriptor, FromWire from_wire) {
  C sample{};
  if (Status decoded = DecodeCdr(bytes, descriptor, &sample); !decoded.ok()) return decoded;
  Msg msg = from_wire(sample);
  FreeDecoded(&sample, descriptor);
  return msg;
}

}  // namespace gaitopt::wire::detail
