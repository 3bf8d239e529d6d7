#include "core/safetensors.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace calica {

namespace fs = std::filesystem;

int64_t SafetensorsTensor::NumElements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

int64_t SafetensorsHeader::NumParameters() const {
  int64_t n = 0;
  for (const auto& t : tensors) n += t.NumElements();
  return n;
}

int SafetensorsDtypeSize(const std::string& dtype) {
  static const std::map<std::string, int> kSizes = {
      {"BOOL", 1}, {"U8", 1},  {"I8", 1},  {"F8_E4M3", 1}, {"F8_E5M2", 1}, {"U16", 2}, {"I16", 2},
      {"F16", 2},  {"BF16", 2}, {"U32", 4}, {"I32", 4},     {"F32", 4},     {"U64", 8}, {"I64", 8},
      {"F64", 8}};
  const auto it = kSizes.find(dtype);
  return it == kSizes.end() ? 0 : it->second;
}

namespace {

uint64_t HeaderLength(const std::string& bytes) {
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);  // little-endian, host-independent
  return n;
}

}  // namespace

SafetensorsHeader DecodeSafetensorsHeader(const std::string& bytes, uint64_t file_bytes, const std::string& path) {
  SafetensorsHeader out;
  out.file_bytes = file_bytes;
  if (file_bytes < 8 || bytes.size() < 8)
    throw InputError(path, "byte 0", "file of " + std::to_string(file_bytes) + " bytes is too short for a safetensors header");
  const uint64_t n = HeaderLength(bytes);
  if (n < 2 || n > file_bytes - 8)
    throw InputError(path, "byte 0", "header length " + std::to_string(n) + " does not fit in a file of " +
                                         std::to_string(file_bytes) + " bytes");
  if (bytes.size() < 8 + n) throw InputError(path, "byte 8", "short read of the JSON header");
  out.header_bytes = n;
  const nlohmann::json j = ParseJsonStrict(bytes.substr(8, static_cast<size_t>(n)), path, 8);
  if (!j.is_object()) throw InputError(path, "byte 8", "header is not a JSON object");
  const uint64_t buffer = out.file_bytes - 8 - n;
  for (const auto& [name, value] : j.items()) {
    const std::string where = "key " + name;
    if (name == "__metadata__") {
      if (!value.is_object()) throw InputError(path, where, "__metadata__ must be an object of strings");
      for (const auto& [k, v] : value.items()) {
        if (!v.is_string()) throw InputError(path, where + "." + k, "metadata values must be strings");
        out.metadata[k] = v.get<std::string>();
      }
      continue;
    }
    if (!value.is_object() || !value.contains("dtype") || !value.contains("shape") || !value.contains("data_offsets"))
      throw InputError(path, where, "tensor entry needs dtype, shape and data_offsets");
    SafetensorsTensor t;
    t.name = name;
    if (!value["dtype"].is_string()) throw InputError(path, where, "dtype must be a string");
    t.dtype = value["dtype"].get<std::string>();
    const int elem = SafetensorsDtypeSize(t.dtype);
    if (elem == 0) throw InputError(path, where, "unknown dtype '" + t.dtype + "'");
    if (!value["shape"].is_array()) throw InputError(path, where, "shape must be an array");
    uint64_t numel = 1;
    for (const auto& d : value["shape"]) {
      if (!d.is_number_unsigned()) throw InputError(path, where, "shape entries must be non-negative integers");
      const uint64_t dim = d.get<uint64_t>();
      if (dim != 0 && numel > std::numeric_limits<uint64_t>::max() / 16 / dim)
        throw InputError(path, where, "shape overflows");
      numel *= dim;
      t.shape.push_back(static_cast<int64_t>(dim));
    }
    const auto& off = value["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      throw InputError(path, where, "data_offsets must be [begin, end]");
    t.begin = off[0].get<uint64_t>();
    t.end = off[1].get<uint64_t>();
    if (t.begin > t.end || t.end > buffer)
      throw InputError(path, where, "data_offsets [" + std::to_string(t.begin) + ", " + std::to_string(t.end) +
                                        "] outside the data buffer of " + std::to_string(buffer) + " bytes");
    if (t.end - t.begin != numel * static_cast<uint64_t>(elem))
      throw InputError(path, where, "data_offsets span " + std::to_string(t.end - t.begin) + " bytes, shape and dtype need " +
                                        std::to_string(numel * elem));
    out.tensors.push_back(std::move(t));
  }
  std::sort(out.tensors.begin(), out.tensors.end(),
            [](const SafetensorsTensor& a, const SafetensorsTensor& b) { return a.begin < b.begin; });
  for (size_t i = 1; i < out.tensors.size(); ++i)
    if (out.tensors[i].begin < out.tensors[i - 1].end)
      throw InputError(path, "key " + out.tensors[i].name, "data overlaps tensor " + out.tensors[i - 1].name);
  // The format's rule: the buffer is indexed entirely, without holes.
  uint64_t cursor = 0;
  for (const SafetensorsTensor& t : out.tensors) {
    if (t.begin != cursor)
      throw InputError(path, "byte " + std::to_string(8 + n + cursor), "gap in the data buffer before tensor " + t.name);
    cursor = t.end;
  }
  if (cursor != buffer)
    throw InputError(path, "byte " + std::to_string(8 + n + cursor),
                     std::to_string(buffer - cursor) + " trailing bytes after the last tensor");
  return out;
}

SafetensorsHeader ReadSafetensorsHeader(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  const uint64_t file_bytes = fs::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read file size");
  std::ifstream in(path, std::ios::binary);
  std::string bytes(8, '\0');
  if (file_bytes >= 8 && !in.read(bytes.data(), 8)) throw InputError(path, "byte 0", "cannot read header length");
  const uint64_t n = file_bytes >= 8 ? HeaderLength(bytes) : 0;
  if (file_bytes >= 8 && n >= 2 && n <= file_bytes - 8) {  // otherwise Decode says why
    bytes.resize(8 + n);
    if (!in.read(bytes.data() + 8, static_cast<std::streamsize>(n))) throw InputError(path, "byte 8", "short read of the JSON header");
  }
  return DecodeSafetensorsHeader(bytes, file_bytes, path);
}

}  // namespace calica
