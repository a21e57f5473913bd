// printf-style formatting into std::string, for log lines and messages.
#pragma once

#include <string>

namespace speclink {

// The formatted text (at most 1023 characters; longer output is cut).
std::string strf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
// The same appended to `out`.
void appendf(std::string& out, const char* fmt, ...) __attribute__((format(printf, 2, 3)));

}  // namespace speclink
