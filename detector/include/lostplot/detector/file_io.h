// Whole-file reading and atomic writing.
#pragma once

#include <string>
#include <string_view>

#include "lostplot/detector/status.h"

namespace lostplot {

// Reads all of `path` into `contents`. "-" is not special here.
Status ReadFile(const std::string& path, std::string* contents);

// Writes `contents` to `path` whole or not at all: the data goes to a
// temporary file in the same folder, which is flushed and then renamed over
// `path`. On failure the temporary file is removed and `path` is untouched.
Status WriteFileAtomically(const std::string& path, std::string_view contents);

}  // namespace lostplot
