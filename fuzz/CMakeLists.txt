# libFuzzer targets for pitlane's JSON readers (PITLANE_FUZZ=ON, clang; run by scripts/fuzz.sh).
foreach(target vehicle setup condition optimize_request)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE pitlane_api)
  # libFuzzer's main only here; the libraries carry its coverage instrumentation (flags.cmake).
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
