# tests of scenes/ (ctest names scenes/...)
