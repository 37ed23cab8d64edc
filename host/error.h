// Errors the host API throws. InputError is for bad input from a user: it names the field, the
// value that was given and what is allowed, so the CLI can print it as one line.
#pragma once

#include <stdexcept>
#include <string>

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

// Quotes a user-given string for an error message.
inline std::string quoted(const std::string& s) { return "'" + s + "'"; }

}  // namespace aerobatch
