// The net configuration reader (calica/net/config.cc on core/yaml_fields.h): the
// shipped files read to the values they hold, omitted keys and empty
// sections keep the defaults, and every problem is a ConfigError naming the
// file, the line and the key.
#include "calica/net/config.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

namespace calica {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseNetConfig(yaml, "net.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(NetConfig, ShippedConfigsReadAsWritten) {
  // Values as written in assets/models/calica-s.yaml.
  const NetConfig s = LoadNetConfig(std::string(CALICA_ASSETS_DIR) + "/models/calica-s.yaml");
  EXPECT_EQ(s.name, "calica-s");
  EXPECT_EQ(s.model.resnet_depth, 18);
  EXPECT_EQ(s.model.width, 0.25);
  EXPECT_EQ(s.model.input_width, 320);
  EXPECT_TRUE(s.model.modality_bn);
  EXPECT_EQ(s.model.variant, "full");
  EXPECT_EQ(s.loss.lq, 2.0);
  EXPECT_EQ(s.labels.ranges.xi, 0.48);
  EXPECT_EQ(s.labels.rig_rot_deg, 2.0);
  EXPECT_EQ(s.labels.image_margin_px, 6);
  EXPECT_EQ(s.gates.sift_min_keypoints, 150);
  EXPECT_TRUE(s.train.sources.empty());
  EXPECT_EQ(s.train.epochs, 20);
  EXPECT_EQ(s.train.lr, 0.003);
  EXPECT_EQ(s.train.photometric_jitter, 0.15);
  EXPECT_EQ(s.train.seed, 1u);
  // The loop fine-tune (issue 20): calica-s with its switches for the loop
  // and real sensors; the architecture must stay calica-s's (--init).
  const NetConfig loop = LoadNetConfig(std::string(CALICA_ASSETS_DIR) + "/models/calica-s-loop.yaml");
  EXPECT_EQ(loop.labels.loop_fraction, 0.5);
  EXPECT_EQ(loop.train.camera_realism.blur_px, 1.0);
  EXPECT_EQ(loop.train.camera_realism.noise, 0.03);
  EXPECT_EQ(loop.train.max_steps, 3000);
  EXPECT_EQ(loop.model.width, s.model.width);
  EXPECT_EQ(loop.model.input_width, s.model.input_width);
  EXPECT_EQ(loop.model.trunk_stages, s.model.trunk_stages);
  EXPECT_EQ(loop.model.modality_bn, s.model.modality_bn);
  EXPECT_EQ(loop.labels.ranges.rot_deg, s.labels.ranges.rot_deg);
  EXPECT_EQ(loop.labels.rig_rot_deg, s.labels.rig_rot_deg);
  EXPECT_EQ(s.labels.loop_fraction, 0.0);
  EXPECT_EQ(s.train.camera_realism.blur_px, 0.0);
  EXPECT_EQ(loop.train.camera_realism.fraction, 1.0);  // the default: every label
  // ft12's recipe: calica-s-loop.yaml with stronger realism on half the labels.
  const NetConfig realism = LoadNetConfig(std::string(CALICA_ASSETS_DIR) + "/models/calica-s-realism.yaml");
  EXPECT_EQ(realism.train.camera_realism.blur_px, 3.0);
  EXPECT_EQ(realism.train.camera_realism.noise, 0.13);
  EXPECT_EQ(realism.train.camera_realism.fraction, 0.5);
  EXPECT_EQ(realism.labels.loop_fraction, loop.labels.loop_fraction);
  EXPECT_EQ(realism.train.max_steps, loop.train.max_steps);
  EXPECT_EQ(realism.train.lr, loop.train.lr);
  EXPECT_EQ(realism.model.width, s.model.width);
  const NetConfig paper = LoadNetConfig(std::string(CALICA_ASSETS_DIR) + "/models/calica-paper.yaml");
  EXPECT_EQ(paper.model.resnet_depth, 50);
  EXPECT_EQ(paper.train.batch_size, 60);
  EXPECT_EQ(paper.train.schedule, "constant");
}

// assets/models/ablation/: each experiment is calica-s.yaml with only the
// paper's switches changed (which branch trains, weight sharing, which
// outputs), so every run shares the architecture, labels, loss and schedule.
TEST(NetConfig, AblationConfigsDifferFromTheShippedOnlyInTheirSwitches) {
  const std::string dir = std::string(CALICA_ASSETS_DIR) + "/models/";
  const NetConfig shipped = LoadNetConfig(dir + "calica-s.yaml");
  struct Expect {
    const char* file;
    bool freeze_rgb, freeze_depth, share_weights;
    const char* variant;
  };
  const Expect table[] = {{"exp1-rgb-frozen", true, false, false, "full"},
                          {"exp2-depth-frozen", false, true, false, "full"},
                          {"exp3-two-trunks", false, false, false, "full"},
                          {"exp4-siamese", false, false, true, "full"},
                          {"isolated-intrinsic", false, false, true, "intrinsic"},
                          {"isolated-extrinsic", false, false, false, "extrinsic"}};
  for (const Expect& e : table) {
    const NetConfig c = LoadNetConfig(dir + "ablation/" + e.file + ".yaml");
    SCOPED_TRACE(e.file);
    EXPECT_EQ(c.model.freeze_rgb, e.freeze_rgb);
    EXPECT_EQ(c.model.freeze_depth, e.freeze_depth);
    EXPECT_EQ(c.model.share_weights, e.share_weights);
    EXPECT_EQ(c.model.variant, e.variant);
    EXPECT_EQ(c.model.resnet_depth, shipped.model.resnet_depth);
    EXPECT_EQ(c.model.width, shipped.model.width);
    EXPECT_EQ(c.model.input_width, shipped.model.input_width);
    EXPECT_EQ(c.model.input_height, shipped.model.input_height);
    EXPECT_EQ(c.model.modality_bn, shipped.model.modality_bn);
    EXPECT_EQ(c.loss.lq, shipped.loss.lq);
    EXPECT_EQ(c.loss.nll, shipped.loss.nll);
    EXPECT_EQ(c.labels.ranges.f_px, shipped.labels.ranges.f_px);
    EXPECT_EQ(c.labels.ranges.rot_deg, shipped.labels.ranges.rot_deg);
    EXPECT_EQ(c.labels.rig_rot_deg, shipped.labels.rig_rot_deg);
    EXPECT_EQ(c.labels.image_margin_px, shipped.labels.image_margin_px);
    EXPECT_EQ(c.train.batch_size, shipped.train.batch_size);
    EXPECT_EQ(c.train.lr, shipped.train.lr);
    EXPECT_EQ(c.train.seed, shipped.train.seed);
    EXPECT_EQ(c.train.val_labels, 512);  // more than the shipped 128: terminal losses compared to ~1 %
    EXPECT_TRUE(c.train.sources.empty());
  }
}

TEST(NetConfig, OmittedKeysAndEmptySectionsKeepTheDefaults) {
  const NetConfig defaults;
  for (const char* yaml : {"", "model:\n", "model: ~\nloss: {}\n", "labels:\n  believed_jitter:\n"}) {
    const NetConfig c = ParseNetConfig(yaml, "net.yaml");
    EXPECT_EQ(c.model.input_width, defaults.model.input_width) << yaml;
    EXPECT_EQ(c.loss.lq, defaults.loss.lq) << yaml;
    EXPECT_EQ(c.labels.believed_jitter_f_px, defaults.labels.believed_jitter_f_px) << yaml;
    EXPECT_EQ(c.yaml, yaml);
  }
  const NetConfig c = ParseNetConfig(
      "labels: {believed_jitter: {f_px: 50, xi: 0.12}}\ntrain:\n  believed_lens_offset: {f_px: 175, xi: -0.6}\n"
      "  sources:\n    - /data/a\n    - {path: /data/b, frames: '10:20', weight: 15}\n",
      "net.yaml");
  EXPECT_EQ(c.labels.believed_jitter_f_px, 50.0);
  EXPECT_EQ(c.labels.believed_jitter_xi, 0.12);
  EXPECT_EQ(c.train.believed_f_offset_px, 175.0);
  EXPECT_EQ(c.train.believed_xi_offset, -0.6);
  ASSERT_EQ(c.train.sources.size(), 2u);
  EXPECT_EQ(c.train.sources[0].path, "/data/a");
  EXPECT_EQ(c.train.sources[0].frames, "");
  EXPECT_EQ(c.train.sources[1].path, "/data/b");
  EXPECT_EQ(c.train.sources[1].frames, "10:20");
  EXPECT_EQ(c.train.sources[0].weight, 1.0);
  EXPECT_EQ(c.train.sources[1].weight, 15.0);
  EXPECT_EQ(c.labels.loop_fraction, 0.0);
  EXPECT_EQ(ParseNetConfig("labels: {loop_fraction: 0.5}\n", "net.yaml").labels.loop_fraction, 0.5);
}

TEST(NetConfig, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(ErrorOf("name: x\nmodel: {widht: 1}\n").rfind("net.yaml:2: key 'model.widht': unknown key", 0), 0u);
  EXPECT_EQ(ErrorOf("model:\n  width: wide\n"), "net.yaml:2: key 'model.width': expected a number, got 'wide'");
  EXPECT_EQ(ErrorOf("gates: {enabled: 2}\n"), "net.yaml:1: key 'gates.enabled': expected true or false, got '2'");
  EXPECT_EQ(ErrorOf("loss:\n  lf: 1\n  lf: 2\n"), "net.yaml:3: key 'loss.lf': duplicate key");
  EXPECT_EQ(ErrorOf("train: {sources: /data}\n"), "net.yaml:1: key 'train.sources': must be a list");
  EXPECT_EQ(ErrorOf("train:\n  sources:\n    - {frames: '1:2'}\n"),
            "net.yaml:3: key 'train.sources[0].path': must not be empty");
  EXPECT_EQ(ErrorOf("train:\n  sources:\n    - {path: a, step: 2}\n").rfind("net.yaml:3: key 'train.sources[0].step'", 0),
            0u);
  EXPECT_EQ(ErrorOf("train:\n  sources:\n    - {path: a, weight: 0}\n"),
            "net.yaml:3: key 'train.sources[0].weight': must be in (0, 1000]");
  EXPECT_EQ(ErrorOf("labels: {loop_fraction: 1.5}\n"), "net.yaml: labels.loop_fraction: must be in [0, 1]");
  EXPECT_EQ(ErrorOf("- a\n"), "net.yaml: expected a YAML map of options");
  EXPECT_NE(ErrorOf("model: [1\n").find("YAML syntax"), std::string::npos);
  // Ranges are Check()'s, with its messages.
  EXPECT_EQ(ErrorOf("model:\n  input_width: 1000000000\n"), "net.yaml: model.input_width/input_height: must be in [32, 2048]");
  EXPECT_EQ(ErrorOf("loss: {lq: 0.5, lt: 1.0}\n"),
            "net.yaml: loss.lq: must be >= loss.lt (the paper penalises rotation more than translation)");
}

}  // namespace
}  // namespace calica
