// Bad inputs to calica::Predictor: a corrupt or missing model file and
// malformed in-memory frames give InputError (never a crash); a bad thread
// count gives ConfigError.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "calica/net/predictor.h"
#include "calica/net/weights.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/core/temp_dir.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

class PredictorBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    tmp_ = std::make_unique<testing_util::TempDir>("calica_predictor_badinput_");
    dir_ = tmp_->path();
    CalicaNet model(ParseNetConfig("model: {input_width: 64, input_height: 32}\n", "test"));
    bytes_ = EncodeSafeTensors(ModelToSafeTensors(model));
    good_ = (dir_ / "good.safetensors").string();
    WriteFileAtomically(good_, bytes_);
  }
  std::unique_ptr<testing_util::TempDir> tmp_;  // per process and test: ctest runs tests in parallel
  fs::path dir_;
  std::string bytes_, good_;
};

// The InputError names the file (the app prints it as the one line).
void ExpectInputErrorNaming(const std::string& path, const std::string& needle) {
  try {
    Predictor p(path);
    ADD_FAILURE() << path << " loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST_F(PredictorBadInput, CorruptModelFile) {
  const std::string bad = (dir_ / "corrupt.safetensors").string();
  // Truncated at the header, inside the header, and inside the tensor data.
  for (size_t n : {size_t(3), size_t(40), bytes_.size() - 7}) {
    WriteFileAtomically(bad, bytes_.substr(0, n));
    ExpectInputErrorNaming(bad, "corrupt.safetensors");
  }
  // A flipped byte in the JSON header.
  std::string flipped = bytes_;
  flipped[10] = '}';
  WriteFileAtomically(bad, flipped);
  ExpectInputErrorNaming(bad, "corrupt.safetensors");
  ExpectInputErrorNaming((dir_ / "missing.safetensors").string(), "missing.safetensors");
  // Control: the intact file loads.
  EXPECT_NO_THROW(Predictor p(good_));
}

TEST_F(PredictorBadInput, ThreadsMustBePositive) { EXPECT_THROW(Predictor p(good_, 0), ConfigError); }

TEST_F(PredictorBadInput, MalformedFrames) {
  const Predictor predictor(good_);
  Calibration believed;  // 1242 x 375
  const LidarCloud cloud = {LidarPoint{10, 0, 0, 0.5f}};
  const cv::Mat right(believed.height, believed.width, CV_8UC3, cv::Scalar(80, 90, 100));
  const auto expect_input_error = [&](const cv::Mat& image, const Calibration& theta, const char* needle) {
    try {
      predictor.Predict(image, cloud, theta);
      ADD_FAILURE() << needle << ": accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_input_error(cv::Mat(100, 200, CV_8UC3, cv::Scalar(0)), believed, "image is 200x100");
  expect_input_error(cv::Mat(believed.height, believed.width, CV_16UC3, cv::Scalar(0)), believed, "8-bit");
  expect_input_error(cv::Mat(believed.height, believed.width, CV_8UC2, cv::Scalar(0)), believed, "channels");
  Calibration broken = believed;
  broken.f = -5;
  expect_input_error(right, broken, "believed theta");
  // Control: the well-formed frame runs (a 1-point cloud is valid input).
  EXPECT_NO_THROW(predictor.Predict(right, cloud, believed));
}

}  // namespace
}  // namespace calica::net
