# calica_core: camera models, transforms, the calibration set, file formats.
add_library(calica_core
  camera_models.cc
  rigid3.cc
  calibration.cc
)
target_include_directories(calica_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_core
  PUBLIC Eigen3::Eigen
)
