// Shared helpers of the api tests: the reference bike as text and JSON, and issue lookups.
#pragma once

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "pitlane/api/codec.hpp"

namespace pitlane::test {

using api::json;

inline std::string reference_file_path() { return std::string(PITLANE_DATA_DIR) + "/vehicles/reference-sport.json"; }

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The reference bike as parsed from the data folder; the tests mutate copies of it.
inline json reference_json() {
  auto doc = api::parse_json(read_text(reference_file_path()));
  EXPECT_TRUE(doc.has_value()) << (doc ? "" : doc.error().message);
  return doc ? *doc : json::object();
}

inline VehicleDescription reference_vehicle() {
  auto v = api::vehicle_from_json(reference_json());
  EXPECT_TRUE(v.has_value()) << (v ? "" : v.error().message);
  return v ? *v : VehicleDescription{};
}

// All issues of an error, one a line, for failure messages.
inline std::string describe(const Error& e) {
  std::string out = e.code + ": " + e.message;
  for (const auto& i : e.issues) out += "\n  [" + i.path + "] " + i.message;
  return out;
}

inline const Issue* find_issue(const Error& e, const std::string& path) {
  for (const auto& i : e.issues)
    if (i.path == path) return &i;
  return nullptr;
}

// Asserts that `e` has an issue at `path` whose message contains `fragment`.
inline ::testing::AssertionResult has_issue(const Error& e, const std::string& path, const std::string& fragment) {
  const Issue* i = find_issue(e, path);
  if (!i) return ::testing::AssertionFailure() << "no issue at " << path << " in\n" << describe(e);
  if (i->message.find(fragment) == std::string::npos)
    return ::testing::AssertionFailure() << "issue at " << path << " says '" << i->message << "', expected it to mention '"
                                         << fragment << "'";
  return ::testing::AssertionSuccess();
}

}  // namespace pitlane::test
