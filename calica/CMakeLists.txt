# calica_net: CaLiCaNet (libtorch), label generation, datasets, training,
# single-pass inference, benchmarks. libtorch stays PRIVATE: the public
# headers (config.h, safetensors.h, train.h, calibrate.h, bench.h,
# predictor.h, tracker.h) are torch-free; net.h / weights.h / data.h are
# internal and include torch.

# The temporal tracker is torch-free and built in every configuration (the
# validator's scoring and its tests need no net); calica_net re-exports it.
find_package(Boost REQUIRED)  # header-only Boost.Math: chi-square quantiles
add_library(calica_tracker tracker.cc edge_alignment.cc)
target_include_directories(calica_tracker PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_tracker PUBLIC calica_core PRIVATE Boost::headers opencv_imgproc)

# Geometric refinement of theta over a window of frames (torch-free, Ceres).
add_library(calica_refine refine.cc nearest_site.cc)
target_include_directories(calica_refine PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_refine PUBLIC calica_core PRIVATE Ceres::ceres opencv_imgproc)

# Experiment: the edge-alignment intrinsics scan over a `calica calibrate`
# result's frames (MODEL_CARD.md, "Edge alignment"). Not part of the CLI.
add_executable(calica-edge-scan edge_scan_main.cc)
target_link_libraries(calica-edge-scan PRIVATE calica_tracker opencv_imgcodecs nlohmann_json::nlohmann_json)

if(NOT CALICA_BUILD_NET)
  add_library(calica_net INTERFACE)
  target_link_libraries(calica_net INTERFACE calica_core calica_tracker calica_refine)
  return()
endif()

find_package(Torch REQUIRED)

add_library(calica_net
  config.cc
  safetensors.cc
  model.cc
  labels.cc
  weights.cc
  data.cc
  train.cc
  predictor.cc
  calibrate.cc
  bench.cc
)
target_include_directories(calica_net PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_net
  PUBLIC calica_core calica_tracker calica_refine yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE ${TORCH_LIBRARIES} opencv_core opencv_imgproc opencv_features2d opencv_imgcodecs
)
target_compile_definitions(calica_net PUBLIC CALICA_HAVE_NET=1
  PRIVATE CALICA_NET_DEFAULT_CONFIG="${CALICA_ASSETS_DIR}/models/calica-s.yaml")
# libtorch's headers are noisy under -Wall -Wextra.
target_compile_options(calica_net PRIVATE -Wno-unused-parameter)

add_executable(calica-net-bench bench_main.cc)
target_link_libraries(calica-net-bench PRIVATE calica_net)
target_compile_definitions(calica-net-bench PRIVATE CALICA_DEFAULT_NET_CONFIG="${CALICA_ASSETS_DIR}/models/calica-s.yaml")
