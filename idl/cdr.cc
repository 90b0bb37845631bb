#include "idl/detail/cdr_stream.h"

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsrt/endian.h>

#include <cstring>
#include <vector>

namespace gaitopt::wire::detail {
namespace {

// Encapsulation identifiers (DDSI-RTPS 2.5, 10.5): plain CDR and XCDR2 in either byte order. The
// parameter-list forms are for mutable types, which gaitopt's IDL does not have.
constexpr unsigned kCdrBe = 0x0000, kCdrLe = 0x0001, kCdr2Be = 0x0006, kCdr2Le = 0x0007, kDCdr2Be = 0x0008,
                   kDCdr2Le = 0x0009;
constexpr bool kHostIsLittleEndian = DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN;
constexpr std::uint32_t kXcdr1 = 1, kXcdr2 = 2;  // Cyclone's CDR_ENC_VERSION_1 and _2

}  // namespace

Status DecodeCdr(std::string_view bytes, const dds_topic_descriptor_t* descriptor, void* sample) {
  if (bytes.size() < 4) return Status::InvalidArgument("sample of " + std::to_string(bytes.size()) + " bytes has no CDR header");
  if (bytes.size() - 4 > UINT32_MAX / 2) return Status::InvalidArgument("sample is too large");
  const unsigned identifier = (static_cast<unsigned char>(bytes[0]) << 8) | static_cast<unsigned char>(bytes[1]);
  std::uint32_t xcdr_version = 0;
  if (identifier == kCdrBe || identifier == kCdrLe) xcdr_version = kXcdr1;
  if (identifier == kCdr2Be || identifier == kCdr2Le || identifier == kDCdr2Be || identifier == kDCdr2Le)
    xcdr_version = kXcdr2;
  if (xcdr_version == 0)
    return Status::InvalidArgument("sample has encapsulation identifier " + std::to_string(identifier) +
                                   ", not plain CDR or XCDR2");
  const bool little_endian = (identifier & 1u) != 0;
  // The options' low two bits count the padding at the end (XTypes 7.6.3.1.2).
  const std::uint32_t padding = static_cast<unsigned char>(bytes[3]) & 3u;
  const auto size = static_cast<std::uint32_t>(bytes.size() - 4);
  if (size < padding) return Status::InvalidArgument("sample is shorter than its padding");
  // Normalising swaps bytes in place and the stream reads aligned values: work on an aligned copy (never
  // empty, as Cyclone's functions take no null buffer even for zero bytes).
  std::vector<std::uint64_t> data(size / 8 + 1);
  std::memcpy(data.data(), bytes.data() + 4, size);
  std::uint32_t offset = 0;
  if (dds_stream_normalize_data(reinterpret_cast<char*>(data.data()), &offset, size - padding,
                                little_endian != kHostIsLittleEndian, xcdr_version, descriptor->m_ops) == nullptr)
    return Status::InvalidArgument(std::string("sample is not a valid ") + descriptor->m_typename + " in CDR");
  dds_istream_t stream;
  dds_istream_init(&stream, offset, data.data(), xcdr_version);
  dds_stream_read(&stream, static_cast<char*>(sample), descriptor->m_ops);
  dds_istream_fini(&stream);
  return Status::Ok();
}

void FreeDecoded(void* sample, const dds_topic_descriptor_t* descriptor) {
  dds_stream_free_sample(sample, descriptor->m_ops);
}

std::string EncodeCdr(const void* sample, const dds_topic_descriptor_t* descriptor) {
  dds_ostream_t stream;
  dds_ostream_init(&stream, 0, kXcdr1);
  dds_stream_write(&stream, static_cast<const char*>(sample), descriptor->m_ops);
  std::string bytes = {0x00, 0x01, 0x00, 0x00};  // CDR_LE, no options
  bytes.append(reinterpret_cast<const char*>(stream.m_buffer), stream.m_index);
  dds_ostream_fini(&stream);
  return bytes;
}

}  // namespace gaitopt::wire::detail
