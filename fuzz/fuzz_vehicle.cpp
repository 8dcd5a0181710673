// libFuzzer target: vehicle documents (parse_json, vehicle_from_json, build_model on success), and
// that an accepted vehicle survives writing and reading back unchanged.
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
  auto v = api::vehicle_from_json(*doc, "/vehicle");
  if (!v) {
    fuzz::check_error(v.error(), "vehicle_from_json");
    fuzz::require(v.error().code == "invalid_vehicle", "vehicle_from_json: unexpected code " + v.error().code);
    return 0;
  }
  // What the codec accepted, it writes; what it writes, it reads back as the same vehicle.
  const api::json written = api::vehicle_to_json(*v);
  auto back = api::vehicle_from_json(written);
  fuzz::require(back.has_value(), "an accepted vehicle is refused once written: " +
                                      (back ? std::string() : back.error().message));
  fuzz::require(api::vehicle_to_json(*back) == written, "an accepted vehicle changes when written and read back");
  (void)api::vehicle_to_text(*v);

  auto m = build_model(*v);
  if (!m) {
    fuzz::check_error(m.error(), "build_model");
    fuzz::require(m.error().code == "invalid_vehicle", "build_model: unexpected code " + m.error().code);
    fuzz::require(!m.error().issues.empty(), "build_model refuses without saying which field");
    return 0;
  }
  fuzz::require(std::isfinite(m->total_mass) && m->total_mass > 0.0, "a built model with a bad total mass");
  fuzz::require(std::isfinite(m->swingarm_angle_extended), "a built model without a rear geometry");
  return 0;
}
