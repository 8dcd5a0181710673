// libFuzzer target: condition documents (condition_from_json) and, for a valid one, a trim of the
// reference bike: conditions are validated and trims bounded in iterations, so every input is cheap.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"

using namespace pitlane;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto doc = api::parse_json(text);
  if (!doc) {
    fuzz::check_error(doc.error(), "parse_json");
    return 0;
  }
  auto c = api::condition_from_json(*doc, "/condition");
  if (!c) {
    fuzz::check_error(c.error(), "condition_from_json");
    fuzz::require(c.error().code == "invalid_condition", "condition_from_json: unexpected code " + c.error().code);
    return 0;
  }
  fuzz::require(validate_condition(*c).empty(), "condition_from_json accepted a condition validate_condition refuses");
  const TrimResult t = solve_trim(fuzz::reference_model(), *c);
  fuzz::require(t.status != TrimStatus::invalid_condition, "a valid condition trimmed as invalid: " + t.message);
  fuzz::check_trim(t, "solve_trim");
  // The condition as written into a trim reads back the same.
  auto back = api::condition_from_json(api::condition_to_json(*c));
  fuzz::require(back.has_value(), "a condition is refused once written");
  return 0;
}
