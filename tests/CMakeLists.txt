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
    PROPERTIES LABELS "${module}")
  # gtest_discover_tests (CMake 3.25) splits a list-valued property into
  # property/value pairs, so extra LABELS are set by a ctest include file that
  # runs after the discovered tests are defined.
  if(ARG_LABELS)
    set(label_file "${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake")
    file(WRITE "${label_file}"
      "foreach(t IN LISTS ${target}_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${module};${ARG_LABELS}\")\nendforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${label_file}")
  endif()
endfunction()

add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(app)
add_subdirectory(calica)
add_subdirectory(validation)
add_subdirectory(deploy)
add_subdirectory(interop)
