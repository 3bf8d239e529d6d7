# libFuzzer targets, one per file parser; scripts/fuzz.sh configures,
# builds (target calica_fuzz) and runs them. With CALICA_FUZZ the top-level
# CMakeLists compiles every library with -fsanitize=fuzzer-no-link; the
# targets link -fsanitize=fuzzer (libFuzzer's main). Clang only.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CALICA_FUZZ needs clang (CC=clang-14 CXX=clang++-14)")
endif()

add_custom_target(calica_fuzz)

add_library(calica_fuzz_input STATIC fuzz_input.cc)
target_link_libraries(calica_fuzz_input PUBLIC calica_core)

# The model file and configuration readers are torch-free sources of
# calica_net, a library that needs libtorch; the fuzz tree builds without it
# (CALICA_BUILD_NET=OFF), so they are compiled here from calica/.
add_library(calica_fuzz_net_parsers STATIC
  ${CMAKE_SOURCE_DIR}/calica/net/config.cc
  ${CMAKE_SOURCE_DIR}/calica/net/safetensors.cc)
target_link_libraries(calica_fuzz_net_parsers PUBLIC calica_core PRIVATE yaml-cpp nlohmann_json::nlohmann_json)

# calica_fuzz_target(NAME LIBS...): NAME.cc -> executable NAME.
function(calica_fuzz_target name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE calica_fuzz_input ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(calica_fuzz ${name})
endfunction()

calica_fuzz_target(fuzz_kitti_object_calib calica_core)
calica_fuzz_target(fuzz_kitti_raw_calib calica_core)
calica_fuzz_target(fuzz_poses calica_core)
calica_fuzz_target(fuzz_oxts calica_core)
calica_fuzz_target(fuzz_calib_json calica_core)
calica_fuzz_target(fuzz_truth_csv calica_core)
calica_fuzz_target(fuzz_velodyne_bin calica_core)
calica_fuzz_target(fuzz_pcd calica_core)
calica_fuzz_target(fuzz_ply calica_core)
calica_fuzz_target(fuzz_safetensors_header calica_core)
calica_fuzz_target(fuzz_safetensors calica_fuzz_net_parsers)
calica_fuzz_target(fuzz_net_config calica_fuzz_net_parsers)
calica_fuzz_target(fuzz_scene_yaml calica_scenes)
calica_fuzz_target(fuzz_suite_yaml calica_validation)
calica_fuzz_target(fuzz_image calica_core)
calica_fuzz_target(fuzz_exr calica_core)
calica_fuzz_target(fuzz_rosbag calica_interop)
