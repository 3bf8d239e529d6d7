// .safetensors header as `calica info` reads it: ReadSafetensorsHeader
// (core/safetensors.h), then the figures info prints.
#include "core/safetensors.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "model.safetensors");
  fuzz::Expect([&] {
    const SafetensorsHeader h = ReadSafetensorsHeader(path);
    CALICA_CHECK(h.file_bytes == size && h.header_bytes + 8 <= size);
    uint64_t previous_end = 0;
    for (const SafetensorsTensor& t : h.tensors) {  // documented: in offset order, no overlap
      CALICA_CHECK(t.begin >= previous_end && t.end >= t.begin && t.end <= size - 8 - h.header_bytes);
      previous_end = t.end;
    }
    h.NumParameters();
  });
  return 0;
}
