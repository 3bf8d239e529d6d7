# tests of sim/ (ctest names sim/...)
