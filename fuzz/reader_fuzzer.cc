// libFuzzer entry point for one binary log reader, chosen at compile time by
// LOSTPLOT_FUZZ_FORMAT (a readers::LogFormat enumerator). Parses the input,
// then selects velocity both by default and with --from-poses, so that the
// rotation and differentiation paths see fuzzed data too. Any crash, hang or
// sanitizer report is a bug; errors returned as Status are expected.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/readers/log_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lostplot;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  readers::ReadOptions options;
  readers::LogContents contents;
  const Status status = readers::ParseLogBuffer(
      bytes, readers::LogFormat::LOSTPLOT_FUZZ_FORMAT, "fuzz", options, &contents);
  if (!status.ok()) return 0;
  VelocityStream stream;
  std::vector<std::string> notes;
  (void)readers::SelectVelocity(contents, options, &stream, &notes);
  options.from_poses = true;
  (void)readers::SelectVelocity(contents, options, &stream, &notes);
  (void)readers::FormatInspectReport(contents, readers::ReadOptions(), true);
  return 0;
}
