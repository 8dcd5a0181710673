// libFuzzer target: optimisation requests (optimization_request_from_json, the CLI's extra keys
// allowed). The optimiser itself is not run: its cost per input would starve the parser's fuzzing.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "pitlane/api/optimize_json.hpp"

using namespace pitlane;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto doc = api::parse_json(text);
  if (!doc) {
    fuzz::check_error(doc.error(), "parse_json");
    return 0;
  }
  auto req = api::optimization_request_from_json(*doc, "", {"vehicle", "setup"});
  if (!req) {
    fuzz::check_error(req.error(), "optimization_request_from_json");
    fuzz::require(req.error().code == "invalid_request", "unexpected code " + req.error().code);
    fuzz::require(!req.error().issues.empty(), "a refused request without an issue");
    return 0;
  }
  fuzz::require(req->max_iterations >= 1 && req->max_iterations <= 100000, "max_iterations out of its range");
  for (const auto& c : req->conditions)
    fuzz::require(validate_condition(c).empty(), "an accepted request holds an invalid condition");
  return 0;
}
