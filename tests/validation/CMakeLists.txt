calica_add_test(validation checkerboard checkerboard_test.cc LIBS calica_validation calica_core ${OpenCV_LIBS})
