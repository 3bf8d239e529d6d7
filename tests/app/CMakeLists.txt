# tests of app/ (ctest names app/...)
