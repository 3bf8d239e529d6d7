#include "calica/net/weights.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/version.h"

namespace calica::net {
namespace {

std::string DtypeName(torch::ScalarType t) {
  switch (t) {
    case torch::kFloat: return "F32";
    case torch::kDouble: return "F64";
    case torch::kLong: return "I64";
    case torch::kInt: return "I32";
    case torch::kByte: return "U8";
    default: return "";
  }
}

std::map<std::string, torch::Tensor> NamedState(CalicaNet& model) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : model->named_parameters(true)) out[p.key()] = p.value();
  for (const auto& b : model->named_buffers(true)) out[b.key()] = b.value();
  return out;
}

// "...<bn>.<tensor>" parts of the tensor names of a shared-trunk BatchNorm
// and of its depth twin (net.h).
const std::string kBnPart = NamePart(kBatchNormName);
const std::string kDepthBnPart = NamePart(kDepthBatchNormName);

}  // namespace

SafeTensorsFile ModelToSafeTensors(CalicaNet& model) {
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "safetensors payloads are little-endian");
  SafeTensorsFile file;
  for (const auto& [name, t] : NamedState(model)) {
    const torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
    SafeTensor st;
    st.dtype = DtypeName(c.scalar_type());
    CALICA_CHECK(!st.dtype.empty());
    st.shape = c.sizes().vec();
    st.bytes.assign(static_cast<const char*>(c.data_ptr()), c.numel() * c.element_size());
    file.tensors.emplace(name, std::move(st));
  }
  const NetConfig& cfg = model->config();
  file.metadata["format"] = kWeightsFormat;
  file.metadata["calica_version"] = kCalicaVersion;
  file.metadata["config_yaml"] = cfg.yaml;
  file.metadata["normalisation"] = nlohmann::json{{"rgb_mean", kRgbMean},
                                                  {"rgb_std", kRgbStd},
                                                  {"depth", "range / max_depth_m, 0 = no point"},
                                                  {"max_depth_m", cfg.labels.max_depth_m},
                                                  {"input_width", cfg.model.input_width},
                                                  {"input_height", cfg.model.input_height}}
                                       .dump();
  return file;
}

void SaveModel(const std::string& path, CalicaNet& model) { WriteSafeTensors(path, ModelToSafeTensors(model)); }

std::vector<std::string> LoadTensorsInto(CalicaNet& model, const SafeTensorsFile& file, const std::string& path,
                                         bool depth_bn_from_shared, bool grow) {
  std::map<std::string, torch::Tensor> state = NamedState(model);
  for (const auto& kv : file.tensors)
    if (!state.count(kv.first)) throw InputError(path, "tensor " + kv.first, "not a tensor of this model (mismatched architecture)");
  std::vector<std::string> grown;
  torch::NoGradGuard ng;
  for (auto& [name, t] : state) {
    auto it = file.tensors.find(name);
    const size_t at = name.find(kDepthBnPart);
    if (it == file.tensors.end() && depth_bn_from_shared && at != std::string::npos)
      it = file.tensors.find(name.substr(0, at) + kBnPart + name.substr(at + kDepthBnPart.size()));
    if (it == file.tensors.end() && grow) {
      grown.push_back(name);
      continue;
    }
    if (it == file.tensors.end()) throw InputError(path, "tensor " + name, "missing from the file");
    const SafeTensor& st = it->second;
    if (st.dtype != DtypeName(t.scalar_type()))
      throw InputError(path, "tensor " + name, "dtype " + st.dtype + ", the model needs " + DtypeName(t.scalar_type()));
    std::vector<int64_t> shape = t.sizes().vec();
    // grow: a file tensor narrower in dimension 1 fills the first channels;
    // any other difference still fails the shape check below.
    const bool wider = grow && t.is_floating_point() && st.shape.size() == shape.size() && shape.size() >= 2 &&
                       st.shape[1] < shape[1];
    if (wider) shape[1] = st.shape[1];
    if (st.shape != shape) throw InputError(path, "tensor " + name, "shape does not match the model");
    torch::Tensor src = torch::empty(shape, t.options().device(torch::kCPU));
    std::memcpy(src.data_ptr(), st.bytes.data(), st.bytes.size());
    if (t.is_floating_point() && !torch::isfinite(src).all().item<bool>())
      throw InputError(path, "tensor " + name, "contains NaN or Inf");
    if (wider) {
      t.zero_();
      t.narrow(1, 0, shape[1]).copy_(src);
      grown.push_back(name);
    } else {
      t.copy_(src);
    }
  }
  return grown;
}

CalicaNet LoadModel(const std::string& path) {
  const SafeTensorsFile file = ReadSafeTensors(path);
  const auto fmt = file.metadata.find("format");
  if (fmt == file.metadata.end() || fmt->second != kWeightsFormat)
    throw InputError(path, "__metadata__.format", std::string("not a calica model (expected ") + kWeightsFormat + ")");
  const auto yaml = file.metadata.find("config_yaml");
  if (yaml == file.metadata.end()) throw InputError(path, "__metadata__.config_yaml", "missing");
  NetConfig config;
  try {
    config = ParseNetConfig(yaml->second, path + ":__metadata__.config_yaml");
  } catch (const ConfigError& e) {
    throw InputError(path, "__metadata__.config_yaml", e.what());
  }
  // A model written before model.modality_bn has no depth BatchNorms and no
  // such key in its config, which would read as the new default (true).
  const bool has_depth_bn = std::any_of(file.tensors.begin(), file.tensors.end(),
                                        [](const auto& kv) { return kv.first.find(kDepthBnPart) != std::string::npos; });
  if (!has_depth_bn && yaml->second.find("modality_bn") == std::string::npos) config.model.modality_bn = false;
  CalicaNet model(config);
  LoadTensorsInto(model, file, path);
  model->eval();
  return model;
}

}  // namespace calica::net
