// CaLiCaNet model configuration YAML: ParseNetConfig (LoadNetConfig = file
// bytes + ParseNetConfig; torch-free source of calica_net compiled in).
#include "calica/net/config.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::Expect([&] { ParseNetConfig(text, "model.yaml"); });
  return 0;
}
