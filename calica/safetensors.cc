#include "calica/safetensors.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"  // the dtype table of the format, shared with `calica info`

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
  if (bytes.size() < 8) throw InputError(path, "byte 0", "file too short for a safetensors header (" + std::to_string(bytes.size()) + " bytes)");
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[i])) << (8 * i);
  if (n < 2 || n > bytes.size() - 8)
    throw InputError(path, "byte 0", "header size " + std::to_string(n) + " exceeds the file (" + std::to_string(bytes.size()) + " bytes): truncated or not safetensors");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<std::ptrdiff_t>(n));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "byte 8", std::string("header is not valid JSON: ") + e.what());
  }
  if (!header.is_object()) throw InputError(path, "byte 8", "header is not a JSON object");
  const uint64_t data_begin = 8 + n;
  const uint64_t data_size = bytes.size() - data_begin;
  SafeTensorsFile file;
  std::vector<std::pair<uint64_t, uint64_t>> spans;
  for (const auto& [name, v] : header.items()) {
    if (name == "__metadata__") {
      if (!v.is_object()) throw InputError(path, "header", "__metadata__ is not an object");
      for (const auto& [k, s] : v.items()) {
        if (!s.is_string()) throw InputError(path, "header", "__metadata__." + k + " is not a string");
        file.metadata[k] = s.get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor " + name;
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") || !v.contains("data_offsets"))
      throw InputError(path, where, "needs dtype, shape and data_offsets");
    SafeTensor t;
    if (!v["dtype"].is_string()) throw InputError(path, where, "dtype is not a string");
    t.dtype = v["dtype"].get<std::string>();
    const int elem = SafetensorsDtypeSize(t.dtype);
    if (elem == 0) throw InputError(path, where, "unknown dtype " + t.dtype);
    if (!v["shape"].is_array()) throw InputError(path, where, "shape is not a list");
    uint64_t count = 1;
    for (const auto& d : v["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0) throw InputError(path, where, "shape entries must be integers >= 0");
      t.shape.push_back(d.get<int64_t>());
      count *= static_cast<uint64_t>(t.shape.back());
      if (count > data_size) throw InputError(path, where, "shape larger than the data section");
    }
    const auto& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      throw InputError(path, where, "data_offsets must be [begin, end]");
    const uint64_t b = off[0].get<uint64_t>(), e = off[1].get<uint64_t>();
    if (b > e || e > data_size)
      throw InputError(path, where, "data_offsets [" + std::to_string(b) + ", " + std::to_string(e) + "] outside the data section of " + std::to_string(data_size) + " bytes (truncated file?)");
    if (e - b != count * elem) throw InputError(path, where, "data_offsets span does not match shape and dtype");
    t.bytes = bytes.substr(data_begin + b, e - b);
    spans.emplace_back(b, e);
    file.tensors.emplace(name, std::move(t));
  }
  std::sort(spans.begin(), spans.end());
  uint64_t cursor = 0;
  for (const auto& [b, e] : spans) {
    if (b != cursor) throw InputError(path, "byte " + std::to_string(data_begin + b), "tensor data overlaps or leaves a gap");
    cursor = e;
  }
  if (cursor != data_size) throw InputError(path, "byte " + std::to_string(data_begin + cursor), "trailing bytes after the last tensor");
  return file;
}

void WriteSafeTensors(const std::string& path, const SafeTensorsFile& file) { WriteFileAtomically(path, EncodeSafeTensors(file)); }

SafeTensorsFile ReadSafeTensors(const std::string& path) { return DecodeSafeTensors(ReadFileBytes(path), path); }

}  // namespace calica
