// .safetensors as the model loader reads it (calica/net/safetensors.h):
// DecodeSafeTensors (ReadSafeTensors = file bytes + DecodeSafeTensors), then,
// as calica/net/weights.cc does, ParseNetConfig on __metadata__.config_yaml.
// Both are torch-free sources of calica_net compiled into this target.
#include "calica/net/config.h"
#include "calica/net/safetensors.h"
#include "core/safetensors.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  SafeTensorsFile file;
  if (!fuzz::Expect([&] { file = DecodeSafeTensors(bytes, "model.safetensors"); })) return 0;
  for (const auto& [name, t] : file.tensors) {  // documented: shape * dtype size == payload
    uint64_t numel = 1;
    for (int64_t d : t.shape) numel *= static_cast<uint64_t>(d);
    CALICA_CHECK(numel * SafetensorsDtypeSize(t.dtype) == t.bytes.size());
  }
  const auto yaml = file.metadata.find("config_yaml");
  if (yaml != file.metadata.end())
    fuzz::Expect([&] { ParseNetConfig(yaml->second, "model.safetensors:__metadata__.config_yaml"); });
  return 0;
}
