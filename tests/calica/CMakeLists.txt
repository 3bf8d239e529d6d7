# The tracker is torch-free: tested in every configuration.
calica_add_test(calica tracker tracker_test.cc LIBS calica_tracker)
calica_add_test(calica edge_alignment edge_alignment_test.cc LIBS calica_tracker opencv_core)
calica_add_test(calica refine refine_test.cc LIBS calica_refine opencv_core Ceres::ceres)
calica_add_test(calica nearest_site nearest_site_test.cc LIBS calica_refine opencv_core opencv_imgproc)
# The net configuration reader is torch-free (as fuzz_net_config compiles it).
calica_add_test(calica config config_test.cc ${CMAKE_SOURCE_DIR}/calica/net/config.cc LIBS calica_core yaml-cpp)

# CaLiCaNet tests (need libtorch; skipped with CALICA_BUILD_NET=OFF).
if(NOT CALICA_BUILD_NET)
  return()
endif()
find_package(Torch REQUIRED)
set(NET_TEST_LIBS calica_net ${TORCH_LIBRARIES} opencv_core opencv_imgproc opencv_imgcodecs)
calica_add_test(calica labels labels_test.cc LIBS ${NET_TEST_LIBS})
calica_add_test(calica augment augment_test.cc LIBS ${NET_TEST_LIBS})
calica_add_test(calica loss loss_test.cc LIBS ${NET_TEST_LIBS})
calica_add_test(calica model model_test.cc LIBS ${NET_TEST_LIBS})
calica_add_test(calica weights weights_test.cc LIBS ${NET_TEST_LIBS})
calica_add_test(calica train train_test.cc LIBS ${NET_TEST_LIBS})
target_compile_definitions(test_calica_train PRIVATE CALICA_EXE="$<TARGET_FILE:calica>")  # the kill-and-resume test
add_dependencies(test_calica_train calica)
calica_add_test(calica distributed distributed_test.cc LIBS ${NET_TEST_LIBS})
# Two calica processes as a Gloo group on this machine (calica/net/distributed.h).
calica_add_test(calica distributed_train distributed_train_test.cc LIBS ${NET_TEST_LIBS} LABELS badinput)
target_compile_definitions(test_calica_distributed_train PRIVATE CALICA_EXE="$<TARGET_FILE:calica>")
add_dependencies(test_calica_distributed_train calica)
# Runs the calica binary on a truncated weight file (exit code 2).
calica_add_test(calica weights_badinput weights_badinput_test.cc LIBS ${NET_TEST_LIBS} LABELS badinput)
add_dependencies(test_calica_weights_badinput calica)
add_dependencies(test_calica_labels calica)  # SyntheticDepthMatchesExr renders a frame with `calica sim`
# Predictor against the inline per-frame path on a real KITTI frame.
calica_add_test(calica predictor predictor_test.cc LIBS ${NET_TEST_LIBS})
# calibrate --refine through the binary (RESULT.json stages, image-space errors).
calica_add_test(calica calibrate_refine calibrate_refine_test.cc LIBS ${NET_TEST_LIBS} nlohmann_json::nlohmann_json)
add_dependencies(test_calica_calibrate_refine calica)
calica_add_test(calica predictor_badinput predictor_badinput_test.cc LIBS ${NET_TEST_LIBS} LABELS badinput)
