// One serialised sample as it travels in a DDS DATA message (the CDR payload behind its 4-byte
// encapsulation header), decoded the way a Cyclone reader decodes it: the bytes are validated and
// normalised by Cyclone's own stream code, deserialised into the idlc-generated struct, and converted to
// the C++ message. Writing does the reverse. Used by the fuzz targets and by tests that build samples a
// well-behaved writer never sends.
#pragma once

#include <string>
#include <string_view>

#include "gait/status.h"

namespace gaitopt::wire {

// The sample, or InvalidArgument naming what is wrong with the bytes (too short, an encapsulation this
// build does not read, or CDR that Cyclone's validation refuses).
template <typename Msg>
Result<Msg> DecodeSample(std::string_view bytes);

// The sample as a writer would send it: plain little-endian CDR (XCDR1) with its header.
template <typename Msg>
std::string EncodeSample(const Msg& msg);

}  // namespace gaitopt::wire
