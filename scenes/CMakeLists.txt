# calica_scenes: procedural scene generators, scene descriptions, drift profiles.
add_library(calica_scenes
  scene.cc
  noise.cc
  mesh_builder.cc
  description.cc
  scene_kinds.cc
  street_kit.cc
  generate.cc
  city.cc
  residential.cc
  highway.cc
  tunnel_painting.cc
  tunnel_wall.cc
  checkerboard.cc
  drift.cc
)
target_link_libraries(calica_scenes PUBLIC calica_core PRIVATE yaml-cpp)
target_compile_definitions(calica_scenes PRIVATE CALICA_ASSETS_DIR="${CALICA_ASSETS_DIR}")
