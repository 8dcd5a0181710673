// libFuzzer target: setup documents (setup_from_json, then apply_setup_json on the reference bike in
// both modes, and build_model on what a setup accepted).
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
  auto setup = api::setup_from_json(*doc, "/setup");
  if (!setup) {
    fuzz::check_error(setup.error(), "setup_from_json");
    return 0;
  }
  const std::string values = doc->contains("values") ? "/setup/values" : "/setup";
  for (SetupMode mode : {SetupMode::pit_lane, SetupMode::development}) {
    auto applied = api::apply_setup_json(fuzz::reference_vehicle(), *setup, values, mode);
    if (!applied) {
      fuzz::check_error(applied.error(), "apply_setup_json");
      for (const auto& i : applied.error().issues)
        fuzz::require(i.path.rfind(values + "/", 0) == 0, "a setup issue outside the setup's values: " + i.path);
      continue;
    }
    auto m = build_model(*applied);
    if (!m) fuzz::check_error(m.error(), "build_model after a setup");
  }
  return 0;
}
