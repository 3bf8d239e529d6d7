// Header of a .safetensors file (https://github.com/huggingface/safetensors):
//   8 bytes: N, unsigned little-endian header length
//   N bytes: UTF-8 JSON {"NAME": {"dtype": "F32", "shape": [..],
//            "data_offsets": [begin, end]}, ..., "__metadata__": {str: str}}
//   rest:    the byte buffer; offsets are relative to its start.
// Only the header is read here (the tensors belong to the network module).
// Validation (the one reader: `calica info` and the model loader give the same
// verdict): N fits in the file, the JSON parses with no duplicate key, each
// tensor has a known dtype, a shape of non-negative integers, end - begin =
// numel * dtype size, and the tensors cover the buffer exactly (no overlap,
// gap or trailing bytes: the format's rule). Anything else throws InputError
// naming the file and the offending key or byte offset.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace calica {

struct SafetensorsTensor {
  std::string name;
  std::string dtype;  // "F32", "F16", "BF16", "F64", "I64", ...
  std::vector<int64_t> shape;
  uint64_t begin = 0, end = 0;  // byte offsets in the data buffer
  int64_t NumElements() const;
};

struct SafetensorsHeader {
  uint64_t header_bytes = 0;  // N
  uint64_t file_bytes = 0;
  std::vector<SafetensorsTensor> tensors;  // in data-offset order
  std::map<std::string, std::string> metadata;
  int64_t NumParameters() const;  // sum of NumElements
};

// Bytes per element of a safetensors dtype, 0 if unknown.
int SafetensorsDtypeSize(const std::string& dtype);

// `bytes`: at least the first 8 + N bytes of a file of `file_bytes` bytes.
SafetensorsHeader DecodeSafetensorsHeader(const std::string& bytes, uint64_t file_bytes, const std::string& path);
// Reads only the header of the file at `path`.
SafetensorsHeader ReadSafetensorsHeader(const std::string& path);

}  // namespace calica
