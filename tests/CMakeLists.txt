find_package(GTest REQUIRED)
include(GoogleTest)

# calica_add_test(module name sources... [LIBS libs...])
# ctest names are "module/Suite.Test".
function(calica_add_test module name)
  cmake_parse_arguments(ARG "" "" "LIBS;LABELS" ${ARGN})
  set(target test_${module}_${name})
  add_executable(${target} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    CALICA_KITTI_ROOT="${CALICA_KITTI_ROOT}"
    CALICA_ASSETS_DIR="${CALICA_ASSETS_DIR}"
    CALICA_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${target} TEST_PREFIX "${module}/" DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${module};${ARG_LABELS}")
endfunction()

add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(app)
add_subdirectory(validation)
