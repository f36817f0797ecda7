#include "ros2_cdr.h"

#include <cstring>
#include <vector>

#include "dds/ddsi/ddsi_cdrstream.h"

namespace lostplot::ros2 {
namespace {

// XCDR version 1 (plain CDR), as CycloneDDS numbers it.
constexpr uint32_t kXcdr1 = 1;

}  // namespace

Status DecodeCdr(std::string_view bytes, const dds_topic_descriptor_t& desc,
                 const std::string& name, void* sample) {
  if (bytes.size() < 4) {
    return Status::Input(name + ": " + std::to_string(bytes.size()) +
                         " bytes, shorter than the 4-byte CDR encapsulation header");
  }
  // Encapsulation: 0x0000 CDR_BE, 0x0001 CDR_LE (XCDR1, as ROS 2 writes it).
  const auto b0 = static_cast<unsigned char>(bytes[0]), b1 = static_cast<unsigned char>(bytes[1]);
  if (b0 != 0 || b1 > 1) {
    return Status::Input(name + ": offset 0: encapsulation 0x" + std::to_string(b0 * 256 + b1) +
                         " is not CDR_BE (0) or CDR_LE (1)");
  }
  const bool little = b1 == 1;
  const bool bswap = little != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  if (bytes.size() - 4 > 0xffffffffu) return Status::Input(name + ": sample too large");
  // Normalising checks every length and swaps in place: work on a copy.
  std::vector<char> data(bytes.begin() + 4, bytes.end());
  const auto size = static_cast<uint32_t>(data.size());
  uint32_t end = 0;
  if (dds_stream_normalize_data(data.data(), &end, size, bswap, kXcdr1, desc.m_ops) == nullptr) {
    return Status::Input(name + ": the " + std::to_string(size) +
                         " bytes after the header are not a whole " + desc.m_typename +
                         " (a length or value beyond offset " + std::to_string(4 + end) + ")");
  }
  dds_istream_t is;
  dds_istream_init(&is, size, data.data(), kXcdr1);
  dds_stream_read(&is, static_cast<char*>(sample), desc.m_ops);
  dds_istream_fini(&is);
  return Status::Ok();
}

void FreeSample(const dds_topic_descriptor_t& desc, void* sample) {
  dds_stream_free_sample(sample, desc.m_ops);
  std::memset(sample, 0, desc.m_size);
}

std::string EncodeCdr(const dds_topic_descriptor_t& desc, const void* sample) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, kXcdr1);
  dds_stream_writeLE(&os, static_cast<const char*>(sample), desc.m_ops);
  std::string out("\x00\x01\x00\x00", 4);
  out.append(reinterpret_cast<const char*>(os.x.m_buffer), os.x.m_index);
  dds_ostreamLE_fini(&os);
  return out;
}

}  // namespace lostplot::ros2
