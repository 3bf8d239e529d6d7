# Benchmarks. `calica bench sim` (sim/bench.h) is the headline number; the
# Google Benchmark binary below gives per-kernel timings on analytic scenes
# for profiling (not run by ctest: timings are never a test).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_sim sim_kernels_benchmark.cc)
  target_link_libraries(bench_sim PRIVATE calica_sim calica_scenes benchmark::benchmark benchmark::benchmark_main)
endif()
