// Shared by the fuzz targets: the reference bike, built once, and checks that abort (so that
// libFuzzer keeps the input) when a property every answer must have is broken.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "pitlane/api/codec.hpp"
#include "pitlane/api/reference.hpp"

namespace pitlane::fuzz {

[[noreturn]] inline void broken(const std::string& what) {
  std::fprintf(stderr, "pitlane fuzz: property broken: %s\n", what.c_str());
  std::abort();
}

inline void require(bool ok, const std::string& what) {
  if (!ok) broken(what);
}

inline const VehicleDescription& reference_vehicle() {
  static const VehicleDescription v = [] {
    auto doc = api::parse_json(api::reference_vehicle_json());
    if (!doc) broken("the embedded reference bike does not parse: " + doc.error().message);
    auto r = api::vehicle_from_json(*doc);
    if (!r) broken("the embedded reference bike is refused: " + r.error().message);
    return *r;
  }();
  return v;
}

inline const Model& reference_model() {
  static const Model m = [] {
    auto r = build_model(reference_vehicle());
    if (!r) broken("the reference bike does not build: " + r.error().message);
    return *r;
  }();
  return m;
}

// An error as a client sees it: a stable code, a message, and a JSON body that serialises (the
// server sends exactly this; a dump that throws would be a 500 or a crash).
inline void check_error(const Error& e, std::string_view where) {
  require(!e.code.empty(), std::string(where) + ": an error without a code");
  require(!e.message.empty(), std::string(where) + ": error " + e.code + " without a message");
  for (const auto& i : e.issues)
    require(!i.message.empty(), std::string(where) + ": issue at '" + i.path + "' without a message");
  (void)api::error_to_json(e).dump();
}

inline void check_trim(const TrimResult& t, std::string_view where) {
  if (t.ok()) {
    require(std::isfinite(t.residual) && t.residual <= 1e-9,
            std::string(where) + ": converged trim with residual " + std::to_string(t.residual));
    for (int i = 0; i < kQuantityCount; ++i)
      require(std::isfinite(t.quantities[i]),
              std::string(where) + ": converged trim with non-finite " + std::string(quantity_table()[i].name));
  } else {
    require(!t.message.empty(), std::string(where) + ": failed trim (" + std::string(status_code(t.status)) +
                                    ") without a message");
  }
  (void)api::trim_to_json(t).dump();
}

}  // namespace pitlane::fuzz
