calica_add_test(core camera_models camera_models_test.cc LIBS calica_core Ceres::ceres ${OpenCV_LIBS})
calica_add_test(core calibration calibration_test.cc LIBS calica_core)
