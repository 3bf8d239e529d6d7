# calica_core: camera models, transforms, the calibration set, file formats.
find_package(PNG REQUIRED)  # image_io.cc decodes PNGs with libpng itself (see there)
find_package(JPEG REQUIRED)  # ... and JPEGs with libjpeg(-turbo)
add_library(calica_core
  camera_models.cc
  rigid3.cc
  calibration.cc
  atomic_file.cc
  kitti_io.cc
  point_cloud_io.cc
  point_cloud_parse.cc
  pcd_reader.cc
  ply_reader.cc
  image_io.cc
  calib_json.cc
  json_io.cc
  exr_header.cc
  safetensors.cc
  dataset.cc
  sha256.cc
  shard.cc
  log.cc
  progress.cc
)
target_include_directories(calica_core PUBLIC ${CMAKE_SOURCE_DIR})
# OpenCV (cv::Mat in image_io.h) and nlohmann_json (calib_json.h) appear in
# public headers; PCL, OpenEXR, libpng and spdlog stay inside the .cc files.
target_link_libraries(calica_core
  PUBLIC Eigen3::Eigen opencv_core nlohmann_json::nlohmann_json
  PRIVATE opencv_imgcodecs opencv_imgproc OpenEXR::OpenEXR pcl_io pcl_common OpenSSL::Crypto spdlog::spdlog PNG::PNG JPEG::JPEG
)
target_include_directories(calica_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(calica_core PRIVATE ${PCL_DEFINITIONS})
