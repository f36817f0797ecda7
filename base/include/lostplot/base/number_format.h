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

// True when `text` is written as a number but lies outside the range of a
// double ("1e400"), so that messages can say so instead of "non-numeric".
bool IsOutOfDoubleRange(std::string_view text);

// A number for a message: at most 6 significant digits ("1e+20",
// "0.00125"), never hundreds of digits.
std::string ShortNumber(double value);

// A table cell: `value` with `decimals` digits after the point ("%.*f"),
// "-" for a non-finite value.
std::string Fixed(double value, int decimals = 3);

// `value` rounded towards zero and clamped to [lo, hi] before the
// conversion (NaN gives lo), so that no double reaches an int out of range.
int SaturatingInt(double value, int lo, int hi);

// `text` with every byte that is a control character (other than newline
// and tab) or not part of valid UTF-8 written as \xHH, so that a message
// never echoes raw bytes of a hostile input to a terminal.
std::string EscapeBytes(std::string_view text);

}  // namespace lostplot
