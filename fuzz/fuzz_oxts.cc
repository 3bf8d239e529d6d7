// One oxts/data/NNNNNNNNNN.txt record: ReadOxtsRecord, then OxtsToPoses on
// it (as the poses of a raw drive are made from its records).
#include "core/kitti_io.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string path = fuzz::WriteInput(data, size, "0000000000.txt");
  fuzz::Expect([&] {
    const OxtsRecord record = ReadOxtsRecord(path);
    OxtsToPoses({record, record});
  });
  return 0;
}
