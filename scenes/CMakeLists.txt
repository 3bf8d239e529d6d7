# calica_scenes: procedural scene generators, scene descriptions, drift profiles.
add_library(calica_scenes
  scene.cc
)
target_link_libraries(calica_scenes PUBLIC calica_core)
