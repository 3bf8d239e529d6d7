# calica_net: CaLiCaNet (libtorch PRIVATE): config, model, label generation,
# datasets, training, weights, single-pass inference; and the `calica
# calibrate` pipeline (../calibrate.cc: net, then refinement).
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
  augment.cc
  weights.cc
  data.cc
  train.cc
  distributed.cc
  predictor.cc
  ../calibrate.cc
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
