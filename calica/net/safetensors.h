// safetensors reader/writer (https://github.com/huggingface/safetensors):
//   8 bytes  little-endian uint64 N = header size
//   N bytes  JSON: {"__metadata__": {str: str}, NAME: {"dtype": "F32",
//            "shape": [..], "data_offsets": [begin, end]}, ...}
//   rest     raw little-endian tensor bytes; offsets are relative to it.
// Hand-written: the format is that small and no Debian package ships a C++
// implementation. Tensors here are plain byte buffers so this file stays
// torch-free; calica/net/weights.cc converts to and from torch tensors.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace calica {

struct SafeTensor {
  std::string dtype;            // "F32", "F64", "I64", "I32", "U8", ...
  std::vector<int64_t> shape;
  std::string bytes;            // little-endian payload
};

struct SafeTensorsFile {
  std::map<std::string, std::string> metadata;  // "__metadata__"
  std::map<std::string, SafeTensor> tensors;    // by name
};

// Bytes per element: core/safetensors.h SafetensorsDtypeSize.

// Serialises (tensors in name order, 8-byte aligned header as the reference
// implementation pads it with spaces). CHECKs that each payload size matches.
std::string EncodeSafeTensors(const SafeTensorsFile& file);
// Parses and validates with core/safetensors.h's DecodeSafetensorsHeader (the
// reader `calica info` uses), then copies each tensor's bytes. Throws
// InputError(path, "byte N" or "key NAME", why).
SafeTensorsFile DecodeSafeTensors(const std::string& bytes, const std::string& path);

void WriteSafeTensors(const std::string& path, const SafeTensorsFile& file);  // atomic
SafeTensorsFile ReadSafeTensors(const std::string& path);

}  // namespace calica
