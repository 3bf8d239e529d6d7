# calica_core: camera models, transforms, the calibration set, file formats.
add_library(calica_core
  camera_models.cc
  rigid3.cc
  calibration.cc
  atomic_file.cc
  kitti_io.cc
  point_cloud_io.cc
  image_io.cc
  calib_json.cc
  json_io.cc
  safetensors.cc
  dataset.cc
  sha256.cc
)
target_include_directories(calica_core PUBLIC ${CMAKE_SOURCE_DIR})
# OpenCV (cv::Mat in image_io.h) and nlohmann_json (calib_json.h) appear in
# public headers; PCL and OpenEXR stay inside the .cc files.
target_link_libraries(calica_core
  PUBLIC Eigen3::Eigen opencv_core nlohmann_json::nlohmann_json
  PRIVATE opencv_imgcodecs OpenEXR::OpenEXR pcl_io pcl_common OpenSSL::Crypto
)
target_include_directories(calica_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(calica_core PRIVATE ${PCL_DEFINITIONS})
