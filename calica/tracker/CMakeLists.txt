# The temporal tracker is torch-free and built in every configuration (the
# validator's scoring and its tests need no net); calica_net re-exports it.
find_package(Boost REQUIRED)  # header-only Boost.Math: chi-square quantiles
add_library(calica_tracker tracker.cc edge_alignment.cc)
target_include_directories(calica_tracker PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_tracker PUBLIC calica_core PRIVATE Boost::headers opencv_imgproc)

# Experiment: the edge-alignment intrinsics scan over a `calica calibrate`
# result's frames (MODEL_CARD.md, "Edge alignment"). Not part of the CLI.
add_executable(calica-edge-scan edge_scan_main.cc)
target_link_libraries(calica-edge-scan PRIVATE calica_tracker opencv_imgcodecs nlohmann_json::nlohmann_json)
