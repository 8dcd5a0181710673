// JSON reading and writing of vehicles (by walking the one schema of vehicle.hpp), setups,
// conditions and trims.
#include "pitlane/api/codec.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <limits>
#include <algorithm>
#include <numbers>
#include <charconv>
#include <set>
#include <sstream>

namespace pitlane::api {

std::string escape_token(std::string_view t) {
  std::string out;
  for (char ch : t) {
    if (ch == '~') out += "~0";
    else if (ch == '/') out += "~1";
    else out += ch;
  }
  return out;
}

std::string type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "a number";
    default: return "an unsupported value";
  }
}

namespace {

// Reads a vehicle by walking visit_vehicle. Every problem becomes an issue with its pointer; unknown
// keys are reported so a typo never passes silently.
class Reader {
 public:
  Reader(const json& root, std::string prefix, std::vector<Issue>& issues) : issues_(issues) {
    frames_.push_back({&root, std::move(prefix), {}});
  }

  void number(const char* name, double& v, Unit, Check) {
    const json* j = field(name, true);
    if (!j) return;
    if (!j->is_number()) return bad(name, "must be a number, not " + type_name(*j));
    v = j->get<double>();
    if (!std::isfinite(v)) bad(name, "must be a finite number");
  }
  void integer(const char* name, int& v, Check) {
    const json* j = field(name, true);
    if (!j) return;
    if (!j->is_number()) return bad(name, "must be a whole number, not " + type_name(*j));
    if (j->is_number_float() && std::floor(j->get<double>()) != j->get<double>())
      return bad(name, "must be a whole number (got " + j->dump() + ")");
    const double d = j->get<double>();
    if (std::abs(d) > 1e9) return bad(name, "is out of range");
    v = static_cast<int>(d);
  }
  void text(const char* name, std::string& v) {
    const json* j = field(name, true);
    if (!j) return;
    if (!j->is_string()) return bad(name, "must be a string, not " + type_name(*j));
    v = j->get<std::string>();
  }
  template <class F>
  void section(const char* name, F&& fn) {
    const json* j = field(name, true);
    if (!j) return;
    if (!j->is_object()) return bad(name, "must be an object, not " + type_name(*j));
    enter(name, *j, fn);
  }
  template <class F>
  void optional_section(const char* name, bool& present, F&& fn) {
    const json* j = field(name, false);
    present = j != nullptr && !j->is_null();
    if (!present) return;
    if (!j->is_object()) {
      present = false;
      return bad(name, "must be an object, not " + type_name(*j));
    }
    enter(name, *j, fn);
  }
  void choice(const char* name, int& v, std::initializer_list<const char*> names, int fallback = -1) {
    const json* j = field(name, fallback < 0);
    if (!j) {
      if (fallback >= 0) v = fallback;  // an optional choice, absent: its default
      return;
    }
    std::string allowed;
    int i = 0;
    for (const char* n : names) {
      if (j->is_string() && j->get<std::string>() == n) {
        v = i;
        return;
      }
      allowed += (i ? ", " : "") + std::string("\"") + n + "\"";
      ++i;
    }
    bad(name, "must be one of " + allowed + (j->is_string() ? " (got " + j->dump() + ")" : ", not " + type_name(*j)));
    // Which fields the section needs depends on the choice: do not blame them for it.
    frames_.back().unsure = true;
    unsure_.push_back(frames_.back().pointer);
  }
  void names(const char* name, unsigned& bits, std::initializer_list<const char*> names) {
    bits = 0;
    const json* j = field(name, false);
    if (!j) return;
    if (!j->is_array()) return bad(name, "must be an array of names, not " + type_name(*j));
    std::string allowed;
    for (const char* n : names) allowed += (allowed.empty() ? "" : ", ") + std::string("\"") + n + "\"";
    for (size_t i = 0; i < j->size(); ++i) {
      const json& e = (*j)[i];
      const std::string at = here(name) + "/" + std::to_string(i);
      int k = 0;
      bool found = false;
      for (const char* n : names) {
        if (e.is_string() && e.get<std::string>() == n) {
          if (bits & (1u << k)) issues_.push_back({at, "names " + e.dump() + " twice"});
          bits |= 1u << k;
          found = true;
        }
        ++k;
      }
      if (!found) issues_.push_back({at, "must be one of " + allowed + (e.is_string() ? " (got " + e.dump() + ")" : "")});
    }
  }
  void numbers(const char* name, std::vector<double>& v, Unit) {
    const json* j = field(name, true);
    if (!j) return;
    if (!j->is_array()) return bad(name, "must be an array of numbers, not " + type_name(*j));
    v.clear();
    for (size_t i = 0; i < j->size(); ++i) {
      if (!(*j)[i].is_number()) {
        issues_.push_back({here(name) + "/" + std::to_string(i), "must be a number"});
        continue;
      }
      v.push_back((*j)[i].get<double>());
    }
  }
  void breaks(const char* name, std::vector<RateBreak>& v) {
    const json* j = field(name, true);
    if (!j) return;
    if (!j->is_array()) return bad(name, "must be an array of {travel, stiffness}, not " + type_name(*j));
    v.assign(j->size(), RateBreak{});
    for (size_t i = 0; i < j->size(); ++i) {
      const json& e = (*j)[i];
      const std::string key = std::to_string(i);
      if (!e.is_object()) {
        issues_.push_back({here(name) + "/" + key, "must be an object {travel, stiffness}"});
        continue;
      }
      frames_.push_back({j, here(name), {}});
      enter(key.c_str(), e, [&] {
        number("travel", v[i].travel, Unit::m, Check::positive);
        number("stiffness", v[i].stiffness, Unit::n_per_m, Check::positive);
      });
      frames_.pop_back();
    }
  }
  void adjustables(const char* name, std::vector<Adjustable>& v) {
    const json* j = field(name, false);
    v.clear();
    if (!j) return;
    if (!j->is_array()) return bad(name, "must be an array, not " + type_name(*j));
    v.assign(j->size(), Adjustable{});
    frames_.push_back({j, here(name), {}});
    for (size_t i = 0; i < j->size(); ++i) {
      const json& e = (*j)[i];
      const std::string key = std::to_string(i);
      if (!e.is_object()) {
        issues_.push_back({here(key.c_str()), "must be an object {path, min, max, ...}"});
        continue;
      }
      Adjustable& a = v[i];
      enter(key.c_str(), e, [&] {
        text("path", a.path);
        number("min", a.min, Unit::none, Check::any);
        number("max", a.max, Unit::none, Check::any);
        if (field("step", false)) number("step", a.step, Unit::none, Check::non_negative);
        if (field("values", false)) numbers("values", a.values, Unit::none);
        if (field("label", false)) text("label", a.label);
      });
    }
    frames_.pop_back();
  }

  // Reports the keys of the root object that the schema did not read.
  void finish() { unknown_keys(frames_.back()); }

  // Pointers of the sections whose layout depends on a choice that could not be read.
  const std::vector<std::string>& unsure() const { return unsure_; }

 private:
  struct Frame {
    const json* node;
    std::string pointer;
    std::set<std::string> seen;
    bool unsure = false;  // a choice of this section could not be read
  };

  std::string here(const char* name) const { return frames_.back().pointer + "/" + escape_token(name); }
  void bad(const char* name, std::string msg) { issues_.push_back({here(name), std::move(msg)}); }

  const json* field(const char* name, bool required) {
    Frame& f = frames_.back();
    f.seen.insert(name);
    if (f.node->is_object()) {
      auto it = f.node->find(name);
      if (it != f.node->end()) return &*it;
    } else if (f.node->is_array()) {
      const size_t i = std::stoul(name);
      if (i < f.node->size()) return &(*f.node)[i];
    }
    if (required && !f.unsure) issues_.push_back({here(name), "is missing"});
    return nullptr;
  }

  template <class F>
  void enter(const char* name, const json& node, F&& fn) {
    frames_.push_back({&node, here(name), {}});
    fn();
    unknown_keys(frames_.back());
    frames_.pop_back();
  }

  void unknown_keys(const Frame& f) {
    if (!f.node->is_object() || f.unsure) return;
    for (auto it = f.node->begin(); it != f.node->end(); ++it)
      if (!f.seen.count(it.key()))
        issues_.push_back({f.pointer + "/" + escape_token(it.key()), "is not a known field here (a typo?)"});
  }

  std::vector<Frame> frames_;
  std::vector<Issue>& issues_;
  std::vector<std::string> unsure_;
};

// Writes in the schema's order when J is nlohmann::ordered_json (files people read), sorted
// with nlohmann::json.
template <class J>
class Writer {
 public:
  explicit Writer(J& root) { stack_.push_back(&root); }
  void number(const char* name, double& v, Unit, Check) { (*stack_.back())[name] = v; }
  void integer(const char* name, int& v, Check) { (*stack_.back())[name] = v; }
  void text(const char* name, std::string& v) { (*stack_.back())[name] = v; }
  template <class F>
  void section(const char* name, F&& fn) {
    J& child = (*stack_.back())[name] = J::object();
    stack_.push_back(&child);
    fn();
    stack_.pop_back();
  }
  template <class F>
  void optional_section(const char* name, bool& present, F&& fn) {
    if (present) section(name, fn);
  }
  void choice(const char* name, int& v, std::initializer_list<const char*> names, int fallback = -1) {
    if (v == fallback) return;  // an optional choice at its default is not written
    (*stack_.back())[name] = *(names.begin() + v);
  }
  void names(const char* name, unsigned& bits, std::initializer_list<const char*> names) {
    if (bits == 0) return;
    J a = J::array();
    int k = 0;
    for (const char* n : names)
      if (bits & (1u << k++)) a.push_back(n);
    (*stack_.back())[name] = a;
  }
  void numbers(const char* name, std::vector<double>& v, Unit) { (*stack_.back())[name] = v; }
  void breaks(const char* name, std::vector<RateBreak>& v) {
    J arr = J::array();
    for (const auto& b : v) {
      J e = J::object();
      e["travel"] = b.travel;
      e["stiffness"] = b.stiffness;
      arr.push_back(e);
    }
    (*stack_.back())[name] = arr;
  }
  void adjustables(const char* name, std::vector<Adjustable>& v) {
    J arr = J::array();
    for (const auto& a : v) {
      J e = J::object();
      e["path"] = a.path;
      e["min"] = a.min;
      e["max"] = a.max;
      if (a.step > 0.0) e["step"] = a.step;
      if (!a.values.empty()) e["values"] = a.values;
      if (!a.label.empty()) e["label"] = a.label;
      arr.push_back(e);
    }
    (*stack_.back())[name] = arr;
  }

 private:
  std::vector<J*> stack_;
};

// "line L, column C" of the 1-based byte position `byte`, for a message a person can act on.
std::string line_column(std::string_view text, size_t byte) {
  size_t line = 1, col = 1;
  for (size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

}  // namespace

// The text with every byte that is not part of a well-formed UTF-8 sequence written as <0xNN>.
// nlohmann quotes the bytes it last read in a parse error as they are; half a multi-byte character
// there would make the error itself unserialisable (dump() throws on invalid UTF-8).
std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  size_t i = 0;
  while (i < text.size()) {
    const auto b = static_cast<unsigned char>(text[i]);
    size_t n = 0;  // length of a well-formed sequence starting here, 0 if none (RFC 3629)
    auto cont = [&](size_t k, unsigned char lo = 0x80, unsigned char hi = 0xBF) {
      if (i + k >= text.size()) return false;
      const auto c = static_cast<unsigned char>(text[i + k]);
      return c >= lo && c <= hi;
    };
    if (b < 0x80) n = 1;
    else if (b >= 0xC2 && b <= 0xDF) n = cont(1) ? 2 : 0;
    else if (b == 0xE0) n = cont(1, 0xA0) && cont(2) ? 3 : 0;
    else if (b == 0xED) n = cont(1, 0x80, 0x9F) && cont(2) ? 3 : 0;  // no surrogates
    else if (b >= 0xE1 && b <= 0xEF) n = cont(1) && cont(2) ? 3 : 0;
    else if (b == 0xF0) n = cont(1, 0x90) && cont(2) && cont(3) ? 4 : 0;
    else if (b >= 0xF1 && b <= 0xF3) n = cont(1) && cont(2) && cont(3) ? 4 : 0;
    else if (b == 0xF4) n = cont(1, 0x80, 0x8F) && cont(2) && cont(3) ? 4 : 0;
    if (n == 0) {
      static constexpr char kHex[] = "0123456789ABCDEF";
      out += "<0x";
      out += kHex[b >> 4];
      out += kHex[b & 0xF];
      out += '>';
      ++i;
    } else {
      out.append(text.substr(i, n));
      i += n;
    }
  }
  return out;
}

namespace {

// Accepts everything and keeps the position and token of the first error.
struct OverflowFinder : nlohmann::json_sax<json> {
  size_t byte = 0;
  std::string token;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t position, const std::string& last_token, const nlohmann::detail::exception&) override {
    byte = position;
    token = last_token;
    return false;
  }
};


std::vector<Issue> to_pointers(const std::vector<Issue>& issues, std::string_view prefix) {
  std::vector<Issue> out;
  for (const auto& i : issues) out.push_back({pointer_from_path(i.path, prefix), i.message});
  return out;
}

}  // namespace

std::string pointer_from_path(std::string_view dotted, std::string_view prefix) {
  std::string out(prefix);
  if (dotted.empty()) return out.empty() ? "" : out;
  size_t start = 0;
  while (start <= dotted.size()) {
    const size_t dot = dotted.find('.', start);
    const std::string_view token = dotted.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start);
    // Two appends, not "/" + token: GCC 12 warns falsely (-Wrestrict) on that concatenation.
    out += '/';
    out += escape_token(token);
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return out;
}

Result<json> parse_json(std::string_view text) {
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    return fail("malformed_json", "the JSON is malformed at " + line_column(text, e.byte) +
                                      (pos != std::string::npos ? ": " + printable(what.substr(pos)) : ""));
  } catch (const json::out_of_range&) {
    // nlohmann refuses a number beyond the range of a double (1e400) with out_of_range, which
    // carries no position; a second, validating pass finds where it is.
    OverflowFinder finder;
    json::sax_parse(text.begin(), text.end(), &finder, json::input_format_t::json, false);
    const size_t start = finder.byte > finder.token.size() ? finder.byte - finder.token.size() + 1 : 1;
    return fail("malformed_json", "the JSON is malformed at " + line_column(text, start) + ": the number " +
                                      printable(finder.token) + " is beyond the range of a double (magnitude at most about 1.8e308)");
  }
}

Result<VehicleDescription> vehicle_from_json(const json& doc, std::string_view prefix) {
  std::vector<Issue> issues;
  VehicleDescription v;
  if (!doc.is_object())
    return fail("invalid_vehicle", "a vehicle must be a JSON object", {{std::string(prefix), "must be an object, not " + type_name(doc)}});
  Reader reader(doc, std::string(prefix), issues);
  visit_vehicle(reader, v);
  reader.finish();
  // The value checks, except on fields the reader already reported and inside sections whose
  // layout it had to guess (a bad "mount" leaves the default mount's fields meaningless). Once the
  // reader has reported anything, defaults stand in for what it could not read and the cross checks
  // would blame fields the user got right (a missing shock mount "breaks" the linkage), so then
  // only each value's own checks apply.
  std::set<std::string> reported;
  for (const auto& i : issues) reported.insert(i.path);
  const bool complete = issues.empty();
  for (const auto& i : to_pointers(complete ? validate_vehicle(v) : validate_fields(v), prefix)) {
    bool covered = false;
    for (const auto& r : reported)
      if (i.path == r || i.path.rfind(r + "/", 0) == 0 || r.rfind(i.path + "/", 0) == 0) covered = true;
    for (const auto& u : reader.unsure())
      if (i.path == u || i.path.rfind(u + "/", 0) == 0) covered = true;
    if (!covered) issues.push_back(i);
  }
  if (!issues.empty()) {
    const std::string msg = issues.size() == 1 ? "the vehicle has 1 problem: " + issues[0].path + " " + issues[0].message
                                               : "the vehicle has " + std::to_string(issues.size()) + " problems";
    return fail("invalid_vehicle", msg, std::move(issues));
  }
  return v;
}

json vehicle_to_json(const VehicleDescription& vehicle) {
  VehicleDescription copy = vehicle;
  json out = json::object();
  Writer<json> w(out);
  visit_vehicle(w, copy);
  return out;
}

std::string vehicle_to_text(const VehicleDescription& vehicle) {
  VehicleDescription copy = vehicle;
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  Writer<nlohmann::ordered_json> w(out);
  visit_vehicle(w, copy);
  return out.dump(2) + "\n";
}

Result<Setup> setup_from_json(const json& doc, std::string_view prefix) {
  if (!doc.is_object())
    return fail("invalid_setup", "a setup must be a JSON object", {{std::string(prefix), "must be an object"}});
  const json* values = &doc;
  std::string base(prefix);
  if (doc.contains("values")) {
    values = &doc["values"];
    base += "/values";
    if (!values->is_object())
      return fail("invalid_setup", "the setup's values must be an object {parameter path: number}",
                  {{base, "must be an object"}});
  }
  Setup s;
  std::vector<Issue> issues;
  for (auto it = values->begin(); it != values->end(); ++it) {
    if (!it->is_number()) {
      issues.push_back({base + "/" + escape_token(it.key()), "must be a number, not " + type_name(*it)});
      continue;
    }
    s[it.key()] = it->get<double>();
  }
  if (!issues.empty()) return fail("invalid_setup", "the setup has values that are not numbers", std::move(issues));
  return s;
}

double unit_factor(Unit si, std::string_view u) {
  struct Row {
    Unit si;
    const char* unit;
    double factor;
  };
  static const Row rows[] = {
      {Unit::m, "m", 1.0},          {Unit::m, "mm", 1e-3},        {Unit::m, "cm", 1e-2},
      {Unit::rad, "rad", 1.0},      {Unit::rad, "deg", std::numbers::pi / 180}, {Unit::rad, "°", std::numbers::pi / 180},
      {Unit::n_per_m, "N/m", 1.0},  {Unit::n_per_m, "N/mm", 1e3}, {Unit::n_per_m, "kN/m", 1e3},
      {Unit::n, "N", 1.0},          {Unit::n, "kN", 1e3},
      {Unit::kg, "kg", 1.0},
      {Unit::count, "teeth", 1.0},  {Unit::count, "", 1.0},
      {Unit::pa, "Pa", 1.0},        {Unit::pa, "kPa", 1e3},       {Unit::pa, "bar", 1e5},
      {Unit::n_s_per_m, "N s/m", 1.0}, {Unit::n_s_per_m, "Ns/m", 1.0}, {Unit::n_s_per_m, "N s/mm", 1e3}, {Unit::n_s_per_m, "Ns/mm", 1e3},
      {Unit::n_m, "N m", 1.0},      {Unit::n_m, "Nm", 1.0},
      {Unit::none, "", 1.0},
  };
  for (const auto& r : rows)
    if (r.si == si && u == r.unit) return r.factor;
  if (u == unit_symbol(si)) return 1.0;
  return std::numeric_limits<double>::quiet_NaN();
}

std::string accepted_units(Unit si) {
  static const std::map<Unit, const char*> words = {
      {Unit::m, "m, mm, cm"}, {Unit::rad, "rad, deg"}, {Unit::n_per_m, "N/m, N/mm"}, {Unit::n, "N, kN"},
      {Unit::kg, "kg"}, {Unit::count, "teeth"}, {Unit::pa, "Pa, kPa, bar"}, {Unit::n_s_per_m, "N s/m, N s/mm"}, {Unit::n_m, "N m"}};
  auto it = words.find(si);
  return it != words.end() ? it->second : unit_symbol(si);
}

namespace {

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// The spring whose rate converts a length of preload into its force ("fork.spring.preload" ->
// "fork.spring.stiffness"); "" for a path that is not a spring preload.
std::string rate_of_preload(const std::string& path) {
  constexpr std::string_view tail = ".preload";
  if (path.size() <= tail.size() || !std::string_view(path).ends_with(tail)) return {};
  return path.substr(0, path.size() - tail.size()) + ".stiffness";
}

}  // namespace

Result<Setup> setup_from_json(const json& doc, const VehicleDescription& vehicle, std::string_view prefix) {
  if (!doc.is_object())
    return fail("invalid_setup", "a setup must be a JSON object", {{std::string(prefix), "must be an object"}});
  const json* values = &doc;
  std::string base(prefix);
  if (doc.contains("values")) {
    values = &doc["values"];
    base += "/values";
    if (!values->is_object())
      return fail("invalid_setup", "the setup's values must be an object {parameter path: value}", {{base, "must be an object"}});
  }
  VehicleDescription v = vehicle;
  std::map<std::string, Unit> units;
  for (const auto& p : list_parameters(v)) units[p.path] = p.unit;
  std::vector<Issue> issues;
  struct Pending {
    std::string path, at;
    double number;
    std::string unit;
  };
  std::vector<Pending> pending;
  Setup s;
  for (auto it = values->begin(); it != values->end(); ++it) {
    const std::string at = base + "/" + escape_token(it.key());
    const json& x = *it;
    if (x.is_number()) {
      s[it.key()] = x.get<double>();
      continue;
    }
    double number = 0;
    std::string unit;
    if (x.is_string()) {
      const std::string text = x.get<std::string>();
      const char* b = text.data();
      const char* e = text.data() + text.size();
      while (b < e && *b == ' ') ++b;
      if (b < e && *b == '+') ++b;
      auto [ptr, ec] = std::from_chars(b, e, number);
      if (ec != std::errc() || !std::isfinite(number)) {
        issues.push_back({at, "'" + text + "' is not a number with a unit (e.g. \"12 mm\", \"9.5 N/mm\")"});
        continue;
      }
      std::string_view rest(ptr, e - ptr);
      while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
      while (!rest.empty() && rest.back() == ' ') rest.remove_suffix(1);
      unit = std::string(rest);
    } else if (x.is_object() && x.contains("value") && x["value"].is_number() && (!x.contains("unit") || x["unit"].is_string()) &&
               x.size() == (x.contains("unit") ? 2u : 1u)) {
      number = x["value"].get<double>();
      unit = x.value("unit", std::string());
    } else {
      issues.push_back({at, "must be a number (SI), a number with its unit (\"12 mm\") or {\"value\": 12, \"unit\": \"mm\"}, not " +
                                std::string(x.type_name())});
      continue;
    }
    pending.push_back({it.key(), at, number, unit});
  }
  // Rates first: mm of preload converts through the setup's own rate when it sets one.
  std::stable_partition(pending.begin(), pending.end(), [](const Pending& p) { return rate_of_preload(p.path).empty(); });
  for (const auto& p : pending) {
    auto u = units.find(p.path);
    if (u == units.end()) {
      issues.push_back({p.at, p.path + " is not a parameter of this vehicle"});
      continue;
    }
    const double f = p.unit.empty() ? 1.0 : unit_factor(u->second, p.unit);  // "0.504" alone is SI
    if (std::isfinite(f)) {
      s[p.path] = p.number * f;
      continue;
    }
    const std::string rate_path = rate_of_preload(p.path);
    const double length = unit_factor(Unit::m, p.unit);
    if (!rate_path.empty() && std::isfinite(length)) {
      double rate = 0;
      if (auto r = s.find(rate_path); r != s.end()) rate = r->second;
      else if (auto g = get_parameter(vehicle, rate_path)) rate = *g;
      s[p.path] = p.number * length * rate;  // N = rate x compression
      continue;
    }
    issues.push_back({p.at, "'" + p.unit + "' is not a unit of " + p.path + " (in " + accepted_units(u->second) +
                                (rate_path.empty() ? "" : ", or mm of compression") + ")"});
  }
  // A bare number read in SI that would fit the adjustable in its workshop unit: say so.
  for (auto it = values->begin(); it != values->end(); ++it) {
    if (!it->is_number()) continue;
    const double x = it->get<double>();
    for (const auto& a : vehicle.adjustables) {
      if (a.path != it.key() || (x >= a.min && x <= a.max)) continue;
      auto u = units.find(a.path);
      if (u == units.end()) continue;
      const char* workshop = u->second == Unit::m ? "mm" : u->second == Unit::n_per_m ? "N/mm" : u->second == Unit::rad ? "deg" : nullptr;
      if (!workshop) continue;
      const double si = x * unit_factor(u->second, workshop);
      if (si < a.min || si > a.max) continue;
      const std::string symbol = unit_symbol(u->second);
      issues.push_back({base + "/" + escape_token(it.key()),
                        short_number(x) + " is outside [" + short_number(a.min) + ", " + short_number(a.max) + "] " + symbol +
                            "; did you mean " + short_number(x) + " " + workshop + "? (a number without a unit is in " +
                            symbol + ": write \"" + short_number(x) + " " + workshop + "\")"});
    }
  }
  if (!issues.empty()) {
    // The message first: the order in which arguments are evaluated is unspecified.
    const std::string message = "the setup has values that cannot be read: " + issues[0].message;
    return fail("invalid_setup", message, std::move(issues));
  }
  return s;
}

Result<VehicleDescription> apply_setup_json(const VehicleDescription& vehicle, const Setup& setup,
                                            std::string_view values_pointer, SetupMode mode) {
  auto r = apply_setup(vehicle, setup, mode);
  if (r) return r;
  Error e = r.error();
  for (auto& i : e.issues) i.path = std::string(values_pointer) + "/" + escape_token(i.path);
  // The setup may also make the vehicle itself invalid (a linkage that no longer closes).
  return std::unexpected(e);
}

Result<Condition> condition_from_json(const json& doc, std::string_view prefix) {
  std::vector<Issue> issues;
  const std::string base(prefix);
  if (!doc.is_object()) return fail("invalid_condition", "a condition must be an object", {{base, "must be an object"}});
  Condition c;
  static const std::set<std::string> known = {"name", "speed", "ax", "ay", "front_brake_share", "engine_brake_share"};
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (!known.count(it.key())) issues.push_back({base + "/" + escape_token(it.key()), "is not a known field of a condition (a typo?)"});
  auto num = [&](const char* key, double& out, bool required) {
    auto it = doc.find(key);
    if (it == doc.end()) {
      if (required) issues.push_back({base + "/" + key, "is missing"});
      return;
    }
    if (!it->is_number()) {
      issues.push_back({base + "/" + key, "must be a number, not " + type_name(*it)});
      return;
    }
    out = it->get<double>();
  };
  num("speed", c.speed, true);
  num("ax", c.ax, false);
  num("ay", c.ay, false);
  num("front_brake_share", c.front_brake_share, false);
  num("engine_brake_share", c.engine_brake_share, false);
  if (auto it = doc.find("name"); it != doc.end()) {
    if (it->is_string()) c.name = it->get<std::string>();
    else issues.push_back({base + "/name", "must be a string"});
  }
  if (issues.empty())
    for (const auto& i : validate_condition(c)) issues.push_back({base + "/" + i.path, i.message});
  if (!issues.empty()) {
    // Built before the call: the order in which arguments are evaluated is unspecified, and
    // std::move(issues) may empty the vector before the message reads issues[0].
    const std::string msg = "the condition is invalid: " + issues[0].path + " " + issues[0].message;
    return fail("invalid_condition", msg, std::move(issues));
  }
  return c;
}

json condition_to_json(const Condition& c) {
  json j = {{"speed", c.speed}, {"ax", c.ax}, {"ay", c.ay}, {"front_brake_share", c.front_brake_share},
            {"engine_brake_share", c.engine_brake_share}};
  if (!c.name.empty()) j["name"] = c.name;
  return j;
}

json trim_to_json(const TrimResult& t, bool with_points) { return trim_to_json(t, StaticLoads{}, with_points); }

namespace {

// Where the trims end (docs/model.md, "Limits"): the condition there, which wheel and how.
json limit_to_json(const TrimLimit& l) {
  json lim = {{"speed", l.speed}, {"ax", l.ax}, {"ay", l.ay}, {"kind", std::string(limit_kind_code(l.kind))}};
  if (!l.wheel.empty()) lim["wheel"] = l.wheel;
  if (std::isfinite(l.lift_ax)) lim["lift"] = {{"speed", l.lift_speed}, {"ax", l.lift_ax}, {"ay", l.lift_ay}};
  return lim;
}

json points_to_json(const TrimPoints& p) {
  auto v = [](const TrimPoints::P& a) { return json::array({a[0], a[1], a[2]}); };
  json pts = {{"front_contact", v(p.front_contact)}, {"rear_contact", v(p.rear_contact)}, {"cog", v(p.cog)},
              {"front_axle", v(p.front_axle)},       {"rear_axle", v(p.rear_axle)},       {"pivot", v(p.pivot)},
              {"steering_head", v(p.steering_head)}, {"steer_axis", v(p.steer_axis)},     {"pinion", v(p.pinion)},
              {"chain_rear", v(p.chain_rear)},       {"chain_front", v(p.chain_front)}};
  if (p.has_shock) {
    pts["shock_top"] = v(p.shock_top);
    pts["shock_bottom"] = v(p.shock_bottom);
  }
  if (p.has_linkage) {
    pts["rocker_pivot"] = v(p.rocker_pivot);
    pts["rod_rocker"] = v(p.rod_rocker);
    pts["rod_mount"] = v(p.rod_mount);
  }
  if (p.shaft) pts["shaft"] = true;
  if (p.has_housing) {
    pts["housing_pivot"] = v(p.housing_pivot);
    pts["torque_arm_frame"] = v(p.torque_arm_frame);
    pts["torque_arm_housing"] = v(p.torque_arm_housing);
  }
  if (p.has_front_arm) {
    pts["front_arm_joint"] = v(p.front_arm_joint);
    pts["front_arm_pivot"] = v(p.front_arm_pivot);
    pts["front_shock_top"] = v(p.front_shock_top);
    pts["front_shock_bottom"] = v(p.front_shock_bottom);
  }
  if (p.has_front_upper_arm) pts["front_upper_arm_pivot"] = v(p.front_upper_arm_pivot);
  return pts;
}

// ---- the trims' JSON text in one pass (append_trim_json) ---------------------------------------
// The same text as trim_to_json(...).dump(): members in the order nlohmann's object (a std::map)
// dumps them, numbers through nlohmann's own shortest round-trip formatting (its to_chars, what
// dump() calls: "60.0", "-0.0", "1e-05"; null for NaN and infinities), strings escaped as dump()
// escapes them. tests/api/trim_json_test.cpp compares the two.

void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[64];
  char* end = nlohmann::detail::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, static_cast<std::size_t>(end - buf));
}

void append_integer(std::string& out, long long v) {
  char buf[24];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, ec == std::errc() ? static_cast<std::size_t>(end - buf) : 0);
}

// Plain printable ASCII is copied between quotes; anything else (a control character, a quote, a
// backslash, a byte of a multi-byte character) goes through dump() itself, with its escapes and
// its refusal of invalid UTF-8.
void append_string(std::string& out, std::string_view s) {
  for (const char c : s) {
    const auto b = static_cast<unsigned char>(c);
    if (b < 0x20 || b >= 0x7f || c == '"' || c == '\\') {
      out += json(std::string(s)).dump();
      return;
    }
  }
  out += '"';
  out.append(s);
  out += '"';
}

// The quantities' indices in the order of their names (a std::map's order of the keys).
const std::vector<int>& quantities_by_name() {
  static const std::vector<int> order = [] {
    const auto& table = quantity_table();
    std::vector<int> o(kQuantityCount);
    for (int i = 0; i < kQuantityCount; ++i) o[i] = i;
    std::sort(o.begin(), o.end(), [&](int a, int b) { return std::string_view(table[a].name) < std::string_view(table[b].name); });
    return o;
  }();
  return order;
}

}  // namespace

json trim_to_json(const TrimResult& t, const StaticLoads& at_rest, bool with_points) {
  json q = json::object();
  if (t.ok()) {
    const auto& table = quantity_table();
    for (int i = 0; i < kQuantityCount; ++i) q[std::string(table[i].name)] = t.quantities[i];
  }
  // (Moved, not copied in: an initializer list copies its lvalues, and the quantities are most
  // of a trim's reply.)
  json out = {{"condition", condition_to_json(t.condition)},
          {"status", std::string(status_code(t.status))},
          {"message", t.message},
          {"iterations", t.iterations},
          {"jacobians", t.jacobians},
          {"residual", std::isfinite(t.residual) ? json(t.residual) : json(nullptr)},
          {"quantities", std::move(q)},
          {"flags", trim_flags(t, at_rest)}};
  if (t.limit) out["limit"] = limit_to_json(*t.limit);
  if (with_points && t.ok()) out["points"] = points_to_json(t.points);
  return out;
}

void append_trim_json(std::string& out, const TrimResult& t, const StaticLoads& at_rest, bool with_points) {
  const Condition& c = t.condition;
  out += "{\"condition\":{\"ax\":";
  append_number(out, c.ax);
  out += ",\"ay\":";
  append_number(out, c.ay);
  out += ",\"engine_brake_share\":";
  append_number(out, c.engine_brake_share);
  out += ",\"front_brake_share\":";
  append_number(out, c.front_brake_share);
  if (!c.name.empty()) {
    out += ",\"name\":";
    append_string(out, c.name);
  }
  out += ",\"speed\":";
  append_number(out, c.speed);
  out += "},\"flags\":[";
  const std::vector<std::string> flags = trim_flags(t, at_rest);
  for (std::size_t i = 0; i < flags.size(); ++i) {
    if (i) out += ',';
    append_string(out, flags[i]);
  }
  out += "],\"iterations\":";
  append_integer(out, t.iterations);
  out += ",\"jacobians\":";
  append_integer(out, t.jacobians);
  if (t.limit) {
    out += ",\"limit\":";
    out += limit_to_json(*t.limit).dump();
  }
  out += ",\"message\":";
  append_string(out, t.message);
  if (with_points && t.ok()) {
    out += ",\"points\":";
    out += points_to_json(t.points).dump();
  }
  out += ",\"quantities\":{";
  if (t.ok()) {
    const auto& table = quantity_table();
    bool first = true;
    for (const int i : quantities_by_name()) {
      if (!first) out += ',';
      first = false;
      out += '"';
      out.append(table[i].name);
      out += "\":";
      append_number(out, t.quantities[i]);
    }
  }
  out += "},\"residual\":";
  append_number(out, t.residual);
  out += ",\"status\":";
  append_string(out, status_code(t.status));
  out += '}';
}

std::string trims_json(const std::vector<TrimResult>& trims, const StaticLoads& at_rest, bool with_points) {
  std::string out;
  out.reserve(64 + trims.size() * 1536);
  out += "{\"trims\":[";
  for (std::size_t i = 0; i < trims.size(); ++i) {
    if (i) out += ',';
    append_trim_json(out, trims[i], at_rest, with_points);
  }
  out += "]}";
  return out;
}

namespace {

std::string csv_number(double v) {
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}

std::string csv_text(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

// The CSV of trims (the server's sweep as text/csv, the CLI's --csv): speed, ax, ay, status,
// iterations, every quantity (SI), the flags, the message.
std::string trims_to_csv(const std::vector<TrimResult>& rows, const StaticLoads& at_rest) {
  const auto& table = quantity_table();
  std::string out = "speed,ax,ay,status,iterations";
  for (const auto& q : table) {
    // Two appends, not "," + name: GCC 12 warns falsely (-Wrestrict) on that concatenation.
    out += ',';
    out += q.name;
  }
  out += ",flags,message\n";
  char buf[40];
  for (const auto& r : rows) {
    out += csv_number(r.condition.speed) + "," + csv_number(r.condition.ax) + "," + csv_number(r.condition.ay) + "," +
           std::string(status_code(r.status)) + "," + std::to_string(r.iterations);
    for (int i = 0; i < kQuantityCount; ++i) {
      out += ',';
      if (r.ok()) {
        std::snprintf(buf, sizeof buf, "%.10g", r.quantities[i]);
        out += buf;
      }
    }
    // The trim's flags as in its JSON (api/flags.hpp), ';'-separated: a cell without quotes.
    out += ',';
    const std::vector<std::string> flags = trim_flags(r, at_rest);
    for (std::size_t k = 0; k < flags.size(); ++k) {
      if (k) out += ';';
      out += flags[k];
    }
    out += "," + csv_text(r.message) + "\n";
  }
  return out;
}

json error_to_json(const Error& e) {
  json errors = json::array();
  for (const auto& i : e.issues) errors.push_back({{"pointer", i.path}, {"message", i.message}});
  return {{"code", e.code}, {"message", e.message}, {"errors", errors}};
}

}  // namespace pitlane::api
