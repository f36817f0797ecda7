// SHA-256 of files, for the provenance of a calibration (OpenSSL libcrypto).
#pragma once

#include <string>
#include <string_view>

#include "lostplot/base/status.h"

namespace lostplot {

// The SHA-256 of `data` as 64 lower-case hex digits.
std::string Sha256Hex(std::string_view data);

// Reads `path` and sets `hex` to its SHA-256. Errors name the file.
Status Sha256File(const std::string& path, std::string* hex);

}  // namespace lostplot
