// Errors as values: a stable code, a message a race engineer understands, and per-field issues.
#pragma once

#include <expected>
#include <string>
#include <vector>

namespace pitlane {

// One offending field: `path` is the dotted parameter path ("fork.spring.stiffness"), empty when
// the problem is not tied to one field.
struct Issue {
  std::string path;
  std::string message;
};

struct Error {
  std::string code;  // stable, snake_case: "invalid_vehicle", "unknown_parameter", ...
  std::string message;
  std::vector<Issue> issues;
};

template <class T>
using Result = std::expected<T, Error>;

inline std::unexpected<Error> fail(std::string code, std::string message, std::vector<Issue> issues = {}) {
  return std::unexpected<Error>(Error{std::move(code), std::move(message), std::move(issues)});
}

}  // namespace pitlane
