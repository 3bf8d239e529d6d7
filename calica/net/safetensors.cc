#include "calica/net/safetensors.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"  // the one header reader, shared with `calica info`

namespace calica {

std::string EncodeSafeTensors(const SafeTensorsFile& file) {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!file.metadata.empty()) {
    nlohmann::ordered_json meta = nlohmann::ordered_json::object();
    for (const auto& [k, v] : file.metadata) meta[k] = v;
    header["__metadata__"] = meta;
  }
  uint64_t offset = 0;
  for (const auto& [name, t] : file.tensors) {
    int64_t n = 1;
    for (int64_t d : t.shape) n *= d;
    CALICA_CHECK(SafetensorsDtypeSize(t.dtype) > 0);
    CALICA_CHECK(static_cast<uint64_t>(n) * SafetensorsDtypeSize(t.dtype) == t.bytes.size());
    header[name] = {{"dtype", t.dtype}, {"shape", t.shape}, {"data_offsets", {offset, offset + t.bytes.size()}}};
    offset += t.bytes.size();
  }
  std::string json = header.dump();
  while ((json.size() + 8) % 8 != 0) json.push_back(' ');
  std::string out(8, '\0');
  const uint64_t n = json.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += json;
  for (const auto& kv : file.tensors) out += kv.second.bytes;
  return out;
}

SafeTensorsFile DecodeSafeTensors(const std::string& bytes, const std::string& path) {
  const SafetensorsHeader header = DecodeSafetensorsHeader(bytes, bytes.size(), path);
  const uint64_t data_begin = 8 + header.header_bytes;
  SafeTensorsFile file;
  file.metadata = header.metadata;
  for (const SafetensorsTensor& t : header.tensors)
    file.tensors[t.name] = SafeTensor{t.dtype, t.shape, bytes.substr(data_begin + t.begin, t.end - t.begin)};
  return file;
}

void WriteSafeTensors(const std::string& path, const SafeTensorsFile& file) { WriteFileAtomically(path, EncodeSafeTensors(file)); }

SafeTensorsFile ReadSafeTensors(const std::string& path) { return DecodeSafeTensors(ReadFileBytes(path), path); }

}  // namespace calica
