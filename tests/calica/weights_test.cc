// Weights in safetensors (calica/net/weights.h, calica/net/safetensors.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "calica/net/weights.h"
#include "core/atomic_file.h"
#include "core/error.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

NetConfig SmallConfig(double width = 0.25) {
  NetConfig c = ParseNetConfig("model: {width: " + std::to_string(width) + ", input_width: 128, input_height: 64}\n", "test");
  return c;
}

// Per process: ctest runs the tests of this file in parallel.
std::string TempPath(const std::string& name) {
  return (fs::temp_directory_path() / ("calica_weights_" + std::to_string(::getpid()) + "_" + name)).string();
}

std::pair<torch::Tensor, torch::Tensor> Inputs() {
  torch::manual_seed(5);
  return {torch::randn({2, 3, 64, 128}), torch::rand({2, 1, 64, 128})};
}

TEST(Weights, SaveLoadGivesBitIdenticalPredictions) {
  torch::manual_seed(1);
  CalicaNet model(SmallConfig());
  auto [rgb, depth] = Inputs();
  {
    // Give the BatchNorm running statistics non-default values.
    torch::NoGradGuard ng;
    model->train();
    model->forward(rgb, depth);
  }
  model->eval();
  const std::string path = TempPath("roundtrip.safetensors");
  SaveModel(path, model);
  CalicaNet loaded = LoadModel(path);
  torch::NoGradGuard ng;
  const Outputs a = model->forward(rgb, depth), b = loaded->forward(rgb, depth);
  EXPECT_TRUE(torch::equal(a.f_n, b.f_n));
  EXPECT_TRUE(torch::equal(a.xi_n, b.xi_n));
  EXPECT_TRUE(torch::equal(a.q, b.q));
  EXPECT_TRUE(torch::equal(a.t_n, b.t_n));
  EXPECT_TRUE(torch::equal(a.log_var, b.log_var));
  // The metadata carries the config, normalisation and version.
  const SafeTensorsFile f = ReadSafeTensors(path);
  EXPECT_EQ(f.metadata.at("format"), kWeightsFormat);
  EXPECT_NE(f.metadata.at("config_yaml").find("input_width: 128"), std::string::npos);
  EXPECT_NE(f.metadata.at("normalisation").find("rgb_mean"), std::string::npos);
  EXPECT_TRUE(f.metadata.count("calica_version"));
  fs::remove(path);
}

TEST(Weights, RefusesMismatchedArchitecture) {
  CalicaNet small(SmallConfig(0.25)), wide(SmallConfig(0.5));
  const SafeTensorsFile f = ModelToSafeTensors(wide);
  EXPECT_THROW(LoadTensorsInto(small, f, "wide.safetensors"), InputError);
  SafeTensorsFile missing = ModelToSafeTensors(small);
  missing.tensors.erase(missing.tensors.begin());
  EXPECT_THROW(LoadTensorsInto(small, missing, "missing.safetensors"), InputError);
  SafeTensorsFile wrong_dtype = ModelToSafeTensors(small);
  for (auto& [name, t] : wrong_dtype.tensors)
    if (t.dtype == "F32") {
      t.dtype = "I32";  // same size, wrong type
      break;
    }
  EXPECT_THROW(LoadTensorsInto(small, wrong_dtype, "dtype.safetensors"), InputError);
  SafeTensorsFile nan = ModelToSafeTensors(small);
  for (auto& [name, t] : nan.tensors)
    if (t.dtype == "F32") {
      const float v = std::numeric_limits<float>::quiet_NaN();
      std::memcpy(t.bytes.data(), &v, 4);
      break;
    }
  EXPECT_THROW(LoadTensorsInto(small, nan, "nan.safetensors"), InputError);
}

// A file written before model.modality_bn (no depth BatchNorms, no key in
// its config) loads as the shared-statistics model it is; a file whose config
// asks for depth BatchNorms it lacks is refused; --init / --recalibrate-bn
// take the missing depth BatchNorms from the shared ones.
TEST(Weights, ReadsFilesWrittenBeforeModalityBn) {
  const std::string yaml = "model: {width: 0.25, input_width: 128, input_height: 64}\n";
  CalicaNet old_model(ParseNetConfig("model: {width: 0.25, input_width: 128, input_height: 64, modality_bn: false}\n", "test"));
  SafeTensorsFile f = ModelToSafeTensors(old_model);
  f.metadata["config_yaml"] = yaml;  // as such a file was written
  const std::string path = TempPath("before-modality-bn.safetensors");
  WriteSafeTensors(path, f);
  CalicaNet loaded = LoadModel(path);
  EXPECT_FALSE(loaded->config().model.modality_bn);
  auto [rgb, depth] = Inputs();
  old_model->eval();
  torch::NoGradGuard ng;
  EXPECT_TRUE(torch::equal(old_model->forward(rgb, depth).t_n, loaded->forward(rgb, depth).t_n));

  f.metadata["config_yaml"] = "model: {width: 0.25, input_width: 128, input_height: 64, modality_bn: true}\n";
  WriteSafeTensors(path, f);
  EXPECT_THROW(LoadModel(path), InputError);

  CalicaNet dual(ParseNetConfig(yaml, "test"));
  ASSERT_TRUE(dual->config().model.modality_bn);
  EXPECT_THROW(LoadTensorsInto(dual, f, path), InputError);
  LoadTensorsInto(dual, f, path, /*depth_bn_from_shared=*/true);
  dual->eval();
  // Same weights and, before any re-estimation, the same statistics for both
  // branches: the same function as the old model.
  EXPECT_TRUE(torch::equal(old_model->forward(rgb, depth).t_n, dual->forward(rgb, depth).t_n));
  fs::remove(path);
}

// calica train --init M --init-grow: a model with model.corr_fine starts
// from a file written without it. The file's tensors load, the new ones
// keep their initialisation, the head's first convolution takes the file's
// weights in its first input channels and 0 in the appended ones, so the
// grown net computes the file's function. Reference: the file's own model.
TEST(Weights, GrowingInAFineCorrelationKeepsTheFilesFunction) {
  const std::string yaml = "model: {width: 0.25, input_width: 128, input_height: 64, corr_fine: ";
  torch::manual_seed(2);
  CalicaNet plain(ParseNetConfig(yaml + "false}\n", "test"));
  auto [rgb, depth] = Inputs();
  {
    torch::NoGradGuard ng;  // non-default running statistics
    plain->train();
    plain->forward(rgb, depth);
  }
  plain->eval();
  const SafeTensorsFile f = ModelToSafeTensors(plain);
  CalicaNet fine(ParseNetConfig(yaml + "true}\n", "test"));
  // Without growth the architectures do not match.
  EXPECT_THROW(LoadTensorsInto(fine, f, "plain.safetensors", true), InputError);
  const std::vector<std::string> grown = LoadTensorsInto(fine, f, "plain.safetensors", true, /*grow=*/true);
  int widened = 0;
  for (const std::string& n : grown) {
    if (n.rfind("corr_fine_", 0) == 0) continue;
    EXPECT_EQ(n.rfind("head.", 0), 0u) << n;  // only the head's first convolution is wider
    ++widened;
  }
  EXPECT_EQ(widened, 1);
  EXPECT_GT(grown.size(), 1u);
  fine->eval();
  torch::NoGradGuard ng;
  const Outputs a = plain->forward(rgb, depth), b = fine->forward(rgb, depth);
  // Same arithmetic but for the zero-weighted channels: float32 round-off.
  EXPECT_TRUE(torch::allclose(a.t_n, b.t_n, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(a.q, b.q, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(a.xi_n, b.xi_n, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(a.f_n, b.f_n, 1e-5, 1e-6));
  // The appended channels carry the fine correlation: weighting them moves the output.
  for (auto& kv : fine->named_parameters()) {
    if (kv.key().rfind("head.", 0) != 0 || std::find(grown.begin(), grown.end(), kv.key()) == grown.end()) continue;
    const int64_t old_in = f.tensors.at(kv.key()).shape[1];
    kv.value().narrow(1, old_in, kv.value().size(1) - old_in).fill_(0.05);
  }
  EXPECT_FALSE(torch::allclose(a.t_n, fine->forward(rgb, depth).t_n, 1e-5, 1e-6));
  // A file of another width is not "grown" into: its shapes differ beyond dimension 1.
  CalicaNet wide(ParseNetConfig("model: {width: 0.5, input_width: 128, input_height: 64, corr_fine: true}\n", "test"));
  EXPECT_THROW(LoadTensorsInto(wide, f, "plain.safetensors", true, true), InputError);
}

TEST(Weights, RefusesCorruptFiles) {
  CalicaNet model(SmallConfig());
  const std::string bytes = EncodeSafeTensors(ModelToSafeTensors(model));
  // Truncated anywhere: header length, header, data.
  for (size_t n : {size_t(0), size_t(5), size_t(40), bytes.size() / 2, bytes.size() - 1})
    EXPECT_THROW(DecodeSafeTensors(bytes.substr(0, n), "t.safetensors"), InputError) << "truncated to " << n;
  // Garbage header length and non-JSON header.
  std::string bad = bytes;
  bad[7] = '\x7f';
  EXPECT_THROW(DecodeSafeTensors(bad, "t.safetensors"), InputError);
  bad = bytes;
  bad[8] = '#';
  EXPECT_THROW(DecodeSafeTensors(bad, "t.safetensors"), InputError);
  EXPECT_THROW(DecodeSafeTensors(bytes + "x", "t.safetensors"), InputError);  // trailing bytes
  EXPECT_NO_THROW(DecodeSafeTensors(bytes, "t.safetensors"));
}

// The format is the reference one: a file written by Python's safetensors
// (header below, produced by safetensors.torch.save_file({"a": torch.ones(2)})
// with metadata {"k": "v"}; layout per the format spec) decodes.
TEST(Weights, ReadsReferenceLayout) {
  const std::string json = R"({"__metadata__":{"k":"v"},"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  std::string file(8, '\0');
  file[0] = static_cast<char>(json.size());
  file += json;
  const float ones[2] = {1.0f, 1.0f};
  file.append(reinterpret_cast<const char*>(ones), 8);
  const SafeTensorsFile f = DecodeSafeTensors(file, "ref.safetensors");
  EXPECT_EQ(f.metadata.at("k"), "v");
  ASSERT_EQ(f.tensors.count("a"), 1u);
  EXPECT_EQ(f.tensors.at("a").shape, std::vector<int64_t>{2});
  // Our encoder pads the header to 8 bytes as the reference does.
  const std::string ours = EncodeSafeTensors(f);
  EXPECT_EQ((ours.size() - 8) % 8, 0u);
  EXPECT_EQ(DecodeSafeTensors(ours, "ours").tensors.at("a").bytes, f.tensors.at("a").bytes);
}

}  // namespace
}  // namespace calica::net
