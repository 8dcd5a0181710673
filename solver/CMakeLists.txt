# solver: the physics. Eigen and the standard library only: no JSON, no I/O.
add_library(pitlane_solver
  src/model.cpp
  src/trim.cpp
  src/sensitivity.cpp
)
target_include_directories(pitlane_solver PUBLIC include PRIVATE src)
target_link_libraries(pitlane_solver PRIVATE Eigen3::Eigen)
