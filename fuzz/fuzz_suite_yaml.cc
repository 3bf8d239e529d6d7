// Validation suite YAML: LoadSuite on the input written as a file (relative
// scene, drift and data paths resolve against its folder, where no other
// file exists; shipped scene names load assets/scenes).
#include "fuzz/fuzz_input.h"
#include "validation/suite.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "suite.yaml");
  fuzz::Expect([&] { LoadSuite(path); });
  return 0;
}
