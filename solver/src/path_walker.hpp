// Walks a vehicle description's schema keeping each field's dotted path ("fork.spring.preload"),
// handing every numeric field to a callback; for descriptions of any scalar S.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "pitlane/solver/vehicle.hpp"

namespace pitlane {

template <class S>
struct PathWalker {
  std::vector<std::string> stack;
  std::function<void(const std::string&, S&, Unit, Check)> on_number;
  std::function<void(const std::string&, int&, Check)> on_integer;
  std::function<void(const std::string&, std::vector<RateBreakT<S>>&)> on_breaks;
  std::function<void(const std::string&, std::vector<S>&)> on_numbers;

  std::string path(const char* leaf) const {
    std::string p;
    for (const auto& s : stack) p += s + ".";
    return p + leaf;
  }
  void number(const char* name, S& v, Unit u, Check c) {
    if (on_number) on_number(path(name), v, u, c);
  }
  void integer(const char* name, int& v, Check c) {
    if (on_integer) on_integer(path(name), v, c);
  }
  void text(const char*, std::string&) {}
  template <class F>
  void section(const char* name, F&& fn) {
    stack.emplace_back(name);
    fn();
    stack.pop_back();
  }
  template <class F>
  void optional_section(const char* name, bool& present, F&& fn) {
    if (present) section(name, fn);
  }
  void choice(const char*, int&, std::initializer_list<const char*>) {}
  void numbers(const char* name, std::vector<S>& v, Unit) {
    if (on_numbers) on_numbers(path(name), v);
  }
  void breaks(const char* name, std::vector<RateBreakT<S>>& b) {
    if (on_breaks) on_breaks(path(name), b);
  }
  void adjustables(const char*, std::vector<Adjustable>&) {}
};

// The numeric field at `path` ("shock.curve.1", "fork.spring.progressive.breaks.0.travel" too),
// or nullptr; integer fields (teeth counts) are not returned.
template <class S>
S* find_number(VehicleDescriptionT<S>& v, const std::string& path) {
  S* found = nullptr;
  PathWalker<S> w;
  w.on_number = [&](const std::string& p, S& x, Unit, Check) {
    if (p == path) found = &x;
  };
  w.on_numbers = [&](const std::string& p, std::vector<S>& xs) {
    for (size_t i = 0; i < xs.size(); ++i)
      if (p + "." + std::to_string(i) == path) found = &xs[i];
  };
  w.on_breaks = [&](const std::string& p, std::vector<RateBreakT<S>>& b) {
    for (size_t i = 0; i < b.size(); ++i) {
      const std::string base = p + "." + std::to_string(i) + ".";
      if (base + "travel" == path) found = &b[i].travel;
      if (base + "stiffness" == path) found = &b[i].stiffness;
    }
  };
  visit_vehicle(w, v);
  return found;
}

}  // namespace pitlane
