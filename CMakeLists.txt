cmake_minimum_required(VERSION 3.20)
project(calica VERSION 0.1.0 LANGUAGES C CXX)

# calica: Lidar-camera self-calibration with simulation in the loop.
# One CMake library per folder; the layer order (DESIGN.md) is
#   core -> scenes -> sim -> calica -> validation -> app
# and nothing links upward.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CALICA_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(CALICA_BUILD_TESTS "Build the gtest suites" ON)
option(CALICA_BUILD_BENCH "Build the Google Benchmark kernels (bench/bench_sim)" ON)
option(CALICA_BUILD_NET "Build calica/ CaLiCaNet (needs libtorch)" ON)
option(CALICA_FUZZ "Build the libFuzzer targets in fuzz/ (clang; scripts/fuzz.sh)" OFF)

if(CALICA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_compile_options(-Wall -Wextra)
if(CALICA_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage for libFuzzer in every library
endif()

# Compiler cache: scripts/setup.sh points CCACHE_BASEDIR at the repo root and
# keeps the cache outside the clone, so a fresh clone (CI) reuses objects.
find_program(CALICA_CCACHE ccache)
if(CALICA_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${CALICA_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CALICA_CCACHE})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d ccalib features2d)
find_package(Ceres 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(PCL 1.12 REQUIRED COMPONENTS common io)
find_package(OpenSSL REQUIRED)  # SHA-256 fingerprints (core/sha256.h)
find_package(TBB REQUIRED)

# Absolute path of the shared KITTI samples, used by tests (they skip when absent).
set(CALICA_KITTI_ROOT "${CMAKE_SOURCE_DIR}/../shared/data/kitti" CACHE PATH "KITTI sample folder")
set(CALICA_ASSETS_DIR "${CMAKE_SOURCE_DIR}/assets")

add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(interop)
add_subdirectory(calica)
add_subdirectory(validation)
add_subdirectory(bench)
add_subdirectory(app)

if(CALICA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CALICA_FUZZ)
  add_subdirectory(fuzz)
endif()
