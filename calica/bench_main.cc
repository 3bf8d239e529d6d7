// calica-net-bench [CONFIG.yaml [MODEL.safetensors]]: RunNetBench standalone,
// until `calica bench net` calls it (app/cmd_bench.cc is owned by sim/).
#include <cstdio>
#include <exception>

#include "calica/bench.h"

int main(int argc, char** argv) {
  calica::NetBenchOptions o;
  o.config_path = argc > 1 ? argv[1] : CALICA_DEFAULT_NET_CONFIG;
  if (argc > 2) o.model_path = argv[2];
  try {
    std::printf("%s", calica::RunNetBench(o).Report().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calica-net-bench: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
