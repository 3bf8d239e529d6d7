# tests of interop/ (ctest names interop/...): KITTI layouts and ROS 1 bags.
# They run the calica binary (CALICA_EXE) and the independent readers in this
# folder (kitti_loader_rules.py, read_bag.py; /usr/bin/python3, python3-rosbag).
function(calica_add_interop_test name source)
  cmake_parse_arguments(ARG "" "" "LABELS" ${ARGN})
  calica_add_test(interop ${name} ${source} LIBS calica_interop calica_core ${ARG_UNPARSED_ARGUMENTS} LABELS ${ARG_LABELS})
  target_compile_definitions(test_interop_${name} PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
    CALICA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(test_interop_${name} calica)
endfunction()

calica_add_interop_test(layout layout_test.cc)
calica_add_interop_test(rosbag rosbag_test.cc calica_ros)
# Bad bags without the net (the ASan/UBSan tree builds no libtorch).
calica_add_interop_test(bag_input bag_input_test.cc calica_ros LABELS badinput)
