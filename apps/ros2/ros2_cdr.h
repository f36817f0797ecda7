// Serialised ROS 2 samples (the bytes of a ROS 2 bag or of a DDS sample
// from rmw_cyclonedds_cpp: a 4-byte encapsulation header, then plain CDR
// (XCDR1), aligned from the end of the header) to and from the C types
// that idlc generates from apps/ros2/idl, through CycloneDDS's own CDR
// stream code (the same code that decodes samples from the network).
#pragma once

#include <string>
#include <string_view>

#include "dds/dds.h"
#include "lostplot/base/status.h"

namespace lostplot::ros2 {

// Decodes `bytes` (encapsulation CDR_LE or CDR_BE) into `sample`, a
// zero-initialised struct of the type `desc` describes or one decoded
// before (its strings and sequences are reused or freed). Bytes that do
// not hold a whole sample of that type (truncated, a string or sequence
// length beyond the end, a bool not 0 or 1) fail with kInputError naming
// the offset; `sample` then holds nothing to free. `name` prefixes
// messages. Free a decoded sample with FreeSample().
Status DecodeCdr(std::string_view bytes, const dds_topic_descriptor_t& desc,
                 const std::string& name, void* sample);

// Frees what DecodeCdr allocated inside `sample` (not `sample` itself) and
// zeroes it.
void FreeSample(const dds_topic_descriptor_t& desc, void* sample);

// Encodes `sample` as CDR_LE with its 4-byte header, as rmw_cyclonedds_cpp
// writes it.
std::string EncodeCdr(const dds_topic_descriptor_t& desc, const void* sample);

}  // namespace lostplot::ros2
