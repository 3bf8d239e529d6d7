# calica_bench: every `calica bench` measurement (sim_bench: sensor simulation
# against its Embree ceiling; net_bench: CaLiCaNet throughput; refine_bench:
# geometric refinement on a rendered window), and the Google Benchmark kernels
# below for profiling (not run by ctest: timings are never a test).
add_library(calica_bench sim_bench.cc)
target_include_directories(calica_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_bench PUBLIC calica_core calica_scenes PRIVATE calica_sim TBB::tbb)
if(CALICA_BUILD_NET)
  find_package(Torch REQUIRED)
  target_sources(calica_bench PRIVATE net_bench.cc refine_bench.cc)
  target_link_libraries(calica_bench PRIVATE calica_net calica_refine ${TORCH_LIBRARIES} fmt::fmt)
  target_compile_definitions(calica_bench PRIVATE
    CALICA_NET_DEFAULT_CONFIG="${CALICA_ASSETS_DIR}/models/calica-s.yaml")
  target_compile_options(calica_bench PRIVATE -Wno-unused-parameter)  # libtorch's headers
endif()

if(CALICA_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_sim sim_kernels_benchmark.cc)
    target_link_libraries(bench_sim PRIVATE calica_sim calica_scenes benchmark::benchmark benchmark::benchmark_main)
  endif()
endif()
