# calica_sim: Embree ray caster, Lidar and camera models, the `calica sim`
# sequence writer (here because it drives the sensors).
# Embree and TBB are PRIVATE: no public sim/ header includes them (the only
# header that does, embree_packet.h, is an implementation detail of sim/*.cc).
find_package(embree 3 REQUIRED)
add_library(calica_sim
  version.cc
  embree_scene.cc
  lidar_model.cc
  lidar.cc
  shading.cc
  camera_renderer.cc
  sequence_writer.cc
)
target_link_libraries(calica_sim
  PUBLIC calica_scenes calica_core opencv_core
  PRIVATE embree TBB::tbb yaml-cpp)
# Where LidarModelByName() finds assets/lidars/<name>.yaml (overridable at
# run time with the environment variable CALICA_ASSETS_DIR).
target_compile_definitions(calica_sim PRIVATE CALICA_DEFAULT_ASSETS_DIR="${CALICA_ASSETS_DIR}")
