# tests of scenes/ (ctest names scenes/...)
calica_add_test(scenes description description_test.cc LIBS calica_scenes)
calica_add_test(scenes generate generate_test.cc LIBS calica_scenes)
calica_add_test(scenes drift drift_test.cc LIBS calica_scenes)
