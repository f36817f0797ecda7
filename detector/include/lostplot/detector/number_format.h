// Shortest round-trip formatting and exact parsing of numbers.
//
// Every number lostplot writes reads back to the same double (std::to_chars's
// shortest form), so outputs can be compared bit for bit with other tools.
#pragma once

#include <string>
#include <string_view>

namespace lostplot {

// Appends the shortest decimal form of `value` that reads back exactly.
// Non-finite values are written as "nan", "inf" or "-inf".
void AppendNumber(double value, std::string* out);

// Appends a decimal integer.
void AppendInt(long long value, std::string* out);

// Returns the shortest round-trip form of `value`.
std::string FormatNumber(double value);

// Parses all of `text` (no leading or trailing blanks allowed beyond what the
// caller trimmed) as a double. Accepts "nan", "inf", "-inf" as well; callers
// that must reject non-finite values check std::isfinite. Returns false when
// `text` is empty or not entirely a number.
bool ParseNumber(std::string_view text, double* value);

}  // namespace lostplot
