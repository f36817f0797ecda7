// libFuzzer entry point for one text target of text_fuzz_bodies.h, chosen
// at compile time by LOSTPLOT_FUZZ_TEXT (the body's name without "Fuzz":
// StreamCsv, DetectorConfig, ServiceConfig).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "text_fuzz_bodies.h"

#define LOSTPLOT_FUZZ_CAT(a, b) a##b
#define LOSTPLOT_FUZZ_BODY(name) LOSTPLOT_FUZZ_CAT(Fuzz, name)

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  lostplot::fuzz::LOSTPLOT_FUZZ_BODY(LOSTPLOT_FUZZ_TEXT)(
      std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
