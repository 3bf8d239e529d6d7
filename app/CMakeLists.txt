add_executable(calica
  main.cc
  cmd_unavailable.cc
  cmd_sim.cc
  cmd_convert.cc
  cmd_bench.cc
  cmd_info.cc
  cmd_train.cc
  cmd_calibrate.cc
  cmd_checkerboard.cc
  cmd_validate.cc
  logging.cc
  threads_option.cc
)
find_package(glog CONFIG REQUIRED)  # Ceres' and libtorch's logger (app/logging.cc routes it)
target_link_libraries(calica PRIVATE calica_core CLI11::CLI11 glog::glog)
target_link_libraries(calica PRIVATE calica_sim)  # sim (sequence writer)
target_link_libraries(calica PRIVATE calica_interop)  # sim --layout, convert, bags
target_link_libraries(calica PRIVATE calica_net)  # train, calibrate (CALICA_HAVE_NET when built)
target_link_libraries(calica PRIVATE calica_validation)  # checkerboard
target_link_libraries(calica PRIVATE calica_bench)  # bench
