// The trims' JSON written in one pass (append_trim_json, trims_json: the server's trim and sweep
// replies) is byte for byte the text of the nlohmann tree that trim_to_json builds, dumped: the
// members' order, every number's formatting, the escapes, null for what is not finite.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pitlane/api/codec.hpp"
#include "pitlane/api/flags.hpp"
#include "test_support.hpp"

namespace pitlane {
namespace {

using api::json;
using api::StaticLoads;
using test::describe;
using test::read_text;

std::string one_pass(const TrimResult& t, const StaticLoads& at_rest, bool points) {
  std::string out = "prefix";  // appended to, not replaced
  api::append_trim_json(out, t, at_rest, points);
  return out.substr(6);
}

void expect_same_text(const TrimResult& t, const StaticLoads& at_rest) {
  for (const bool points : {false, true}) {
    SCOPED_TRACE(std::string(status_code(t.status)) + (points ? " with points" : ""));
    EXPECT_EQ(one_pass(t, at_rest, points), api::trim_to_json(t, at_rest, points).dump());
  }
}

Model model_of(const std::string& file) {
  auto doc = api::parse_json(read_text(std::string(PITLANE_DATA_DIR) + "/vehicles/" + file));
  EXPECT_TRUE(doc.has_value());
  auto v = api::vehicle_from_json(doc ? *doc : json::object());
  EXPECT_TRUE(v.has_value()) << (v ? "" : describe(v.error()));
  auto m = build_model(v ? *v : VehicleDescription{});
  EXPECT_TRUE(m.has_value()) << (m ? "" : describe(m.error()));
  return m ? *m : Model{};
}

TEST(api_trim_json, one_pass_text_is_the_trees_dump_for_solved_trims) {
  // Each front and rear suspension (their points differ), converged trims and failed ones (a
  // wheelie, beyond the grip with its located limit, an invalid condition).
  int failed = 0, limits = 0;
  for (const char* file : {"reference-sport.json", "telelever-sport.json", "duolever-sport.json", "paralever-sport.json",
                           "shaft-sport.json", "racing-125.json"}) {
    SCOPED_TRACE(file);
    const Model model = model_of(file);
    const StaticLoads at_rest = api::static_loads(model);
    for (const auto& [speed, ax, ay] : {std::tuple{0.0, 0.0, 0.0}, std::tuple{60.0, -8.0, 0.0}, std::tuple{30.0, 5.0, 6.0},
                                        std::tuple{40.0, 0.0, 14.0}, std::tuple{20.0, 12.0, 0.0}, std::tuple{50.0, -14.0, 0.0},
                                        std::tuple{-1.0, 0.0, 0.0}}) {
      Condition c;
      c.speed = speed;
      c.ax = ax;
      c.ay = ay;
      c.front_brake_share = 0.8;
      c.name = "T1 \"hairpin\"";
      const TrimResult t = solve_trim(model, c);
      failed += t.ok() ? 0 : 1;
      limits += t.limit ? 1 : 0;
      expect_same_text(t, at_rest);
      expect_same_text(t, StaticLoads{});
    }
  }
  EXPECT_GT(failed, 0);  // the failures' text was compared too
  EXPECT_GT(limits, 0);
}

TEST(api_trim_json, one_pass_text_is_the_trees_dump_for_awkward_values) {
  const Model model = model_of("reference-sport.json");
  Condition c;
  c.speed = 60.0;
  c.ax = -8.0;
  TrimResult base = solve_trim(model, c);
  ASSERT_TRUE(base.ok()) << base.message;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  // Numbers at the edges of nlohmann's formatting: zeros of either sign, integers, the switch to
  // exponents on both sides, the extremes, what is not finite.
  const double numbers[] = {0.0, -0.0, 1.0, -60.0, 0.1, 1e-4, 1e-5, 1.5e-7, 123456789012345.0, 1e15, 1e16, 1e21,
                            5e-324, std::numeric_limits<double>::max(), -std::numeric_limits<double>::min(), 1.0 / 3.0,
                            2.0 / 3.0 * 1e-300, nan, inf, -inf};
  for (std::size_t k = 0; k < std::size(numbers); ++k) {
    TrimResult t = base;
    const double v = numbers[k];
    t.condition.speed = v;
    t.condition.engine_brake_share = v;
    t.residual = v;
    for (std::size_t i = 0; i < t.quantities.size(); ++i) t.quantities[i] = i % 3 == 0 ? v : base.quantities[i] * (1.0 + v);
    SCOPED_TRACE(k);
    expect_same_text(t, StaticLoads{});
  }
  // Strings: quotes, backslashes, control characters, DEL, UTF-8, the empty name.
  for (const std::string& s : {std::string(""), std::string("plain"), std::string("a \"quoted\" \\ name"),
                              std::string("tab\there\nnewline\r\x01\x1f"), std::string("del\x7f"),
                              std::string("Kurve \xc3\xa4 \xe2\x86\x92 \xf0\x9f\x8f\x8d")}) {
    TrimResult t = base;
    t.condition.name = s;
    t.message = s;
    t.flags = {s, "front_bottomed"};
    SCOPED_TRACE(s);
    expect_same_text(t, StaticLoads{});
  }
  // A failed trim with a limit and its lift point, and one without the lift point or the wheel.
  TrimResult f = base;
  f.status = TrimStatus::friction_limit;
  f.message = "the rear tyre cannot supply the force";
  f.limit = TrimLimit{55.0, -7.5, 0.25, LimitKind::slip, "rear", -7.9, 0.3, 54.0};
  expect_same_text(f, StaticLoads{});
  f.limit = TrimLimit{55.0, -7.5, 0.25, LimitKind::slip, "", nan, nan, nan};
  expect_same_text(f, StaticLoads{});
  // Invalid UTF-8 is refused as dump() refuses it.
  TrimResult bad = base;
  bad.message = "\xff\xfe";
  EXPECT_THROW((void)api::trim_to_json(bad, StaticLoads()).dump(), json::type_error);
  std::string out;
  EXPECT_THROW(api::append_trim_json(out, bad, StaticLoads()), json::type_error);
}

TEST(api_trim_json, the_list_is_the_trees_dump) {
  const Model model = model_of("reference-sport.json");
  const StaticLoads at_rest = api::static_loads(model);
  std::vector<TrimResult> trims;
  for (const double ax : {-8.0, 0.0, 3.0}) {
    Condition c;
    c.speed = 40.0;
    c.ax = ax;
    trims.push_back(solve_trim(model, c));
  }
  for (const bool points : {false, true}) {
    json list = json::array();
    for (const auto& t : trims) list.push_back(api::trim_to_json(t, at_rest, points));
    EXPECT_EQ(api::trims_json(trims, at_rest, points), json({{"trims", list}}).dump());
  }
  EXPECT_EQ(api::trims_json({}, at_rest), json({{"trims", json::array()}}).dump());
}

}  // namespace
}  // namespace pitlane
