# calica_sim: Embree ray caster, Lidar and camera models, sequence writer.
find_package(embree 3 REQUIRED)
add_library(calica_sim
  version.cc
)
target_link_libraries(calica_sim PUBLIC calica_scenes PRIVATE embree TBB::tbb)
