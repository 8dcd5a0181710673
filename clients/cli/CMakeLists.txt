# pitlane: the command-line client (in-process trims and sweeps).
add_executable(pitlane main.cpp load.cpp optimize_command.cpp)
target_link_libraries(pitlane PRIVATE pitlane_api CLI11::CLI11 fmt::fmt)
target_compile_definitions(pitlane PRIVATE
  PITLANE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  PITLANE_VERSION="${PROJECT_VERSION}")
