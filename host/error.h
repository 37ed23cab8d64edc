// Errors the host API throws. InputError is for bad input from a user: it names the field, the
// value that was given and what is allowed, so the CLI can print it as one line.
#pragma once

#include <cctype>
#include <charconv>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace aerobatch {

class InputError : public std::runtime_error {
 public:
  InputError(const std::string& field, const std::string& value, const std::string& allowed)
      : std::runtime_error(field + ": got " + value + "; allowed: " + allowed),
        field_(field),
        value_(value),
        allowed_(allowed) {}

  const std::string& field() const { return field_; }
  const std::string& value() const { return value_; }
  const std::string& allowed() const { return allowed_; }

 private:
  std::string field_, value_, allowed_;
};

// A number for an error message: the shortest text that reads back as the same value (1e-30,
// 0.35, nan), where std::to_string's six fixed decimals print 1e-30 as 0.000000 and 4000 as
// 4000.000000.
template <class T>
std::string number_text(T v) {
  static_assert(std::is_arithmetic_v<T>, "number_text takes a number");
  if constexpr (std::is_integral_v<T>) {
    return std::to_string(v);
  } else {
    char buf[32];
    return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
  }
}

// Quotes a user-given string for an error message.
inline std::string quoted(const std::string& s) { return "'" + s + "'"; }

// Whether a user-given number's text may be read by strtod and its kind: they skip leading white
// space, so " 5" would pass where "5 " fails, and strtoull reads " -1" as 2^64 - 1.
inline bool number_text_starts_well(const std::string& s) {
  return !s.empty() && !std::isspace(static_cast<unsigned char>(s[0]));
}

}  // namespace aerobatch
