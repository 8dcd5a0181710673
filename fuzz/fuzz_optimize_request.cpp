// libFuzzer target: optimisation requests (optimization_request_from_json, the CLI's extra keys
// allowed). By default the optimiser is not run: its cost per input would starve the parser's
// fuzzing. PITLANE_FUZZ_OPTIMIZE=1 runs it on the reference bike too, on small requests (at most 3
// conditions and 3 independents) cut to 3 iterations and 0.05 s, for its validation and its
// answers.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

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

  static const bool run_optimizer = std::getenv("PITLANE_FUZZ_OPTIMIZE") != nullptr;
  if (!run_optimizer || req->conditions.size() > 3 || req->independents.size() > 3) return 0;
  req->max_iterations = std::min(req->max_iterations, 3);
  req->time_limit = std::min(req->time_limit, 0.05);
  auto r = optimize(fuzz::reference_vehicle(), *req);
  if (!r) {
    fuzz::check_error(r.error(), "optimize");
    return 0;
  }
  // trim_failed stops before the optimisation, with the trims that failed and no independents.
  if (r->status != OptimizationStatus::trim_failed)
    fuzz::require(r->independents.size() == req->independents.size(), "a result without every independent");
  else
    fuzz::require(!r->trims_before.empty() && !r->message.empty(), "a trim_failed result without its trims");
  for (const auto& t : r->trims_before) fuzz::check_trim(t, "optimize: trims_before");
  for (const auto& t : r->trims_after) fuzz::check_trim(t, "optimize: trims_after");
  (void)api::optimization_result_to_json(*r).dump();
  return 0;
}
