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

// DecodeSample and EncodeSample of a message family, given its trait W (Wire<Msg> or Ros2Wire<Msg>: the
// generated type C, Descriptor(), ToWire and FromWire) and the Scratch its ToWire borrows into.
template <typename W, typename Msg>
Result<Msg> DecodeVia(std::string_view bytes) {
  typename W::C sample{};
  if (Status decoded = DecodeCdr(bytes, W::Descriptor(), &sample); !decoded.ok()) return decoded;
  Msg msg = W::FromWire(sample);
  FreeDecoded(&sample, W::Descriptor());
  return msg;
}

template <typename W, typename Scratch, typename Msg>
std::string EncodeVia(const Msg& msg) {
  typename W::C sample{};
  Scratch scratch;
  W::ToWire(msg, &sample, &scratch);
  return EncodeCdr(&sample, W::Descriptor());
}

}  // namespace gaitopt::wire::detail
