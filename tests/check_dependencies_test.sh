#!/usr/bin/env bash
# Self-test of check_dependencies.sh: a minimal fake tree passes, and each forbidden include put
# into a copy of it makes the check fail and name the file, line and include.
#
# usage: check_dependencies_test.sh PATH/TO/check_dependencies.sh
set -u

check=${1:?usage: $0 PATH/TO/check_dependencies.sh}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0

put() {  # tree relative_path lines...
  local file="$1/$2"
  shift 2
  mkdir -p "$(dirname "$file")"
  printf '%s\n' "$@" > "$file"
}

# A clean tree with every module and every include the rules allow.
clean="$work/clean"
put "$clean" solver/CMakeLists.txt \
  '# solver: no JSON, no I/O; it would be wrong to link nlohmann_json here (a comment, not a link).' \
  'add_library(pitlane_solver src/model.cpp)' \
  'target_link_libraries(pitlane_solver PRIVATE Eigen3::Eigen)'
put "$clean" solver/include/pitlane/solver/model.hpp \
  '// fake public header' '#pragma once' '#include <vector>' '#include <expected>' '#include "pitlane/solver/error.hpp"'
put "$clean" solver/include/pitlane/solver/error.hpp '// fake' '#pragma once' '#include <string>'
put "$clean" solver/src/suspension.hpp '// fake private header' '#pragma once' '#include <cmath>' '#include <Eigen/Dense>'
put "$clean" solver/src/model.cpp \
  '// fake' '#include "pitlane/solver/model.hpp"' '#include "suspension.hpp"' '#include <coin/IpTNLP.hpp>' \
  '#include <IpIpoptApplication.hpp>' '#include <math.h>' '#include <unsupported/Eigen/AutoDiff>'
put "$clean" storage/include/pitlane/storage/db.hpp '// fake' '#pragma once' '#include <string>'
put "$clean" storage/src/db.cpp '// fake' '#include <sqlite3.h>' '#include "pitlane/storage/db.hpp"'
put "$clean" api/include/pitlane/api/codec.hpp \
  '// fake' '#pragma once' '#include <nlohmann/json.hpp>' '#include "pitlane/solver/model.hpp"'
put "$clean" api/src/codec.cpp \
  '// fake' '#include "pitlane/api/codec.hpp"' '#include "pitlane/storage/db.hpp"' '#include <fmt/format.h>' \
  '// #include <httplib.h>   (commented out: not an include)'
put "$clean" api/src/reference.cpp.in '// fake generated source' '#include "pitlane/api/codec.hpp"'
put "$clean" server/src/routes.hpp '// fake' '#pragma once' '#include <httplib.h>'
put "$clean" server/src/main.cpp \
  '// fake' '#include "routes.hpp"' '#include "pitlane/api/codec.hpp"' '#include "pitlane/server/config.hpp"'
put "$clean" server/include/pitlane/server/config.hpp '// fake' '#pragma once'
put "$clean" clients/cli/main.cpp \
  '// fake' '#include <httplib.h>' '#include <CLI/CLI.hpp>' '#include <fmt/format.h>' '#include "pitlane/api/codec.hpp"'
put "$clean" bench/trim_bench.cpp '// fake' '#include "pitlane/api/codec.hpp"' '#include <chrono>'
# tests/ is not scanned: the physics tests include solver/src on purpose.
put "$clean" tests/solver/tire_test.cpp '// fake' '#include "tire.hpp"' '#include <gtest/gtest.h>'

if ! out=$("$check" "$clean" 2>&1); then
  echo "FAIL: the clean tree is refused:"
  echo "$out"
  failures=$((failures + 1))
fi

if "$check" >/dev/null 2>&1; then
  echo "FAIL: no argument must be a usage error"
  failures=$((failures + 1))
fi

n=0
# expect_violation file line_to_append [expected text in the output]
expect_violation() {
  local file=$1 text=$2 case_dir out rc line
  n=$((n + 1))
  case_dir="$work/case$n"
  cp -R "$clean" "$case_dir"
  mkdir -p "$(dirname "$case_dir/$file")"
  printf '%s\n' "$text" >> "$case_dir/$file"
  line=$(wc -l < "$case_dir/$file" | tr -d ' ')
  out=$("$check" "$case_dir" 2>&1)
  rc=$?
  if [[ $rc -ne 1 ]]; then
    echo "FAIL: '$text' in $file: exit $rc, expected 1"
    echo "$out" | sed 's/^/    /'
    failures=$((failures + 1))
  elif [[ "$out" != *"$file:$line:"* ]]; then
    echo "FAIL: '$text' in $file: the output does not name $file:$line"
    echo "$out" | sed 's/^/    /'
    failures=$((failures + 1))
  elif [[ $file != *CMakeLists.txt && "$out" != *"${text#*include }"* ]]; then
    echo "FAIL: '$text' in $file: the output does not show the include"
    echo "$out" | sed 's/^/    /'
    failures=$((failures + 1))
  fi
}

# solver: Eigen, std and its own headers only; Ipopt in solver/src only.
expect_violation solver/src/model.cpp '#include <nlohmann/json.hpp>'
expect_violation solver/src/model.cpp '#include <fmt/format.h>'
expect_violation solver/src/model.cpp '  #  include <httplib.h>'
expect_violation solver/src/model.cpp '#include <sqlite3.h>'
expect_violation solver/src/model.cpp '#include <CLI/CLI.hpp>'
expect_violation solver/src/model.cpp '#include <boost/optional.hpp>'
expect_violation solver/src/model.cpp '#include "pitlane/api/codec.hpp"'
expect_violation solver/include/pitlane/solver/model.hpp '#include <IpStdCInterface.h>'
expect_violation solver/include/pitlane/solver/model.hpp '#include <coin/IpTNLP.hpp>'
expect_violation solver/include/pitlane/solver/model.hpp '#include "../../../src/suspension.hpp"'
expect_violation solver/CMakeLists.txt 'target_link_libraries(pitlane_solver PRIVATE nlohmann_json::nlohmann_json)'
# storage: sqlite3, std and its own headers only.
expect_violation storage/src/db.cpp '#include <nlohmann/json.hpp>'
expect_violation storage/src/db.cpp '#include "pitlane/solver/model.hpp"'
# api: no HTTP, no database, no server.
expect_violation api/src/codec.cpp '#include <httplib.h>'
expect_violation api/src/codec.cpp '#include <sqlite3.h>'
expect_violation api/src/codec.cpp '#include "pitlane/server/config.hpp"'
expect_violation api/src/codec.cpp '#include "../../solver/src/suspension.hpp"'
expect_violation api/src/codec.cpp '#include <IpTNLP.hpp>'
# Nobody includes server/; sqlite3 and Ipopt stay in their modules; httplib stays at the edges.
expect_violation clients/cli/main.cpp '#include "../../server/src/routes.hpp"'
expect_violation clients/cli/main.cpp '#include <sqlite3.h>'
expect_violation server/src/main.cpp '#include <sqlite3.h>'
expect_violation server/src/main.cpp '#include <IpIpoptApplication.hpp>'
expect_violation bench/trim_bench.cpp '#include <httplib.h>'
expect_violation clients/web/wasm/shim.cpp '#include <httplib.h>'

if ((failures > 0)); then
  echo "check_dependencies_test: $failures of $((n + 2)) checks failed"
  exit 1
fi
echo "check_dependencies_test: the clean tree passes and all $n violations are caught"
