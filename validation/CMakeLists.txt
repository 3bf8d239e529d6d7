# calica_validation: suites, simulation-in-the-loop runner, checkerboard baseline, reports, gate.
# So far: the checkerboard baseline (issue 6).
add_library(calica_validation
  checkerboard.cc
)
target_link_libraries(calica_validation
  PUBLIC calica_core
  PRIVATE calica_scenes Ceres::ceres ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
