# Compiler flags of the fuzz build (PITLANE_FUZZ=ON): every target instrumented for libFuzzer's
# coverage and checked by ASan and UBSan; included before the libraries are defined.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PITLANE_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()
# fuzzer-no-link: coverage instrumentation in the libraries; only the fuzz targets link libFuzzer's main.
# UBSan aborts on its first finding so that libFuzzer records the input as a crash.
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                    -fno-omit-frame-pointer -g)
add_link_options(-fsanitize=address,undefined)

# Clang 14 on GCC 12's libstdc++ has no std::expected (see compat/expected): the shim is found
# first, and steps aside when the library has the real one.
include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-std=c++2b")
check_cxx_source_compiles("#include <expected>\nint main() { std::expected<int, int> e = 1; return *e - 1; }"
                          PITLANE_HAVE_STD_EXPECTED)
unset(CMAKE_REQUIRED_FLAGS)
if(NOT PITLANE_HAVE_STD_EXPECTED)
  message(STATUS "pitlane fuzz: the standard library has no usable std::expected; using fuzz/compat/expected")
  include_directories(BEFORE SYSTEM "${CMAKE_CURRENT_LIST_DIR}/compat")
endif()
