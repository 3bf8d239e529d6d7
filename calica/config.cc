#include "calica/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/threads.h"
#include "scenes/yaml_fields.h"  // CheckNoDuplicateKeys

namespace calica {
namespace {

class Reader {
 public:
  Reader(const YAML::Node& node, std::string prefix, std::string where)
      : node_(node), prefix_(std::move(prefix)), where_(std::move(where)) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) Fail(prefix_, "must be a mapping");
  }
  template <typename T>
  void Get(const std::string& key, T* value) {
    seen_.insert(key);
    if (!node_ || node_.IsNull()) return;
    const YAML::Node v = node_[key];
    if (!v) return;
    try {
      *value = v.as<T>();
    } catch (const YAML::Exception&) {
      Fail(prefix_ + key, "wrong type (line " + std::to_string(v.Mark().line + 1) + ")");
    }
  }
  YAML::Node Child(const std::string& key) {
    seen_.insert(key);
    if (!node_ || node_.IsNull()) return YAML::Node();
    return node_[key];
  }
  void RejectUnknown() const {
    if (!node_ || node_.IsNull()) return;
    for (const auto& kv : node_) {
      if (!kv.first.IsScalar())
        Fail(prefix_ + "?", "a key must be a plain name (line " + std::to_string(kv.first.Mark().line + 1) + ")");
      const std::string key = kv.first.Scalar();
      if (!seen_.count(key))
        Fail(prefix_ + key, "unknown option (line " + std::to_string(kv.first.Mark().line + 1) + ")");
    }
  }
  [[noreturn]] void Fail(const std::string& key, const std::string& why) const {
    throw ConfigError(where_ + ": " + key + ": " + why);
  }

 private:
  YAML::Node node_;
  std::string prefix_, where_;
  std::set<std::string> seen_;
};

}  // namespace

std::string NetConfig::Check() const {
  const auto& m = model;
  if (m.resnet_depth != 18 && m.resnet_depth != 34 && m.resnet_depth != 50) return "model.resnet_depth: must be 18, 34 or 50";
  if (!(m.width > 0.0 && m.width <= 4.0)) return "model.width: must be in (0, 4]";
  // At most 2048 px a side: KITTI frames (1242 x 375) are scaled down to the
  // input; larger inputs only cost memory (activations grow with the area).
  if (m.input_width < 32 || m.input_height < 32 || m.input_width > 2048 || m.input_height > 2048)
    return "model.input_width/input_height: must be in [32, 2048]";
  if (m.trunk_stages < 1 || m.trunk_stages > 4) return "model.trunk_stages: must be 1..4";
  if (m.corr_max_disp < 0 || m.corr_max_disp > 8) return "model.corr_max_disp: must be 0..8";
  if (m.corr_fine && m.trunk_stages < 2) return "model.corr_fine: needs trunk_stages >= 2 (a stage before the last)";
  if (m.head_channels < 1 || m.fc_width < 1 || m.head_channels > 4096 || m.fc_width > 65536)
    return "model.head_channels/fc_width: must be in [1, 4096] / [1, 65536]";
  if (m.pool_h < 1 || m.pool_w < 1 || m.pool_h > 64 || m.pool_w > 64) return "model.pool_h/pool_w: must be in [1, 64]";
  if (m.variant != "full" && m.variant != "intrinsic" && m.variant != "extrinsic")
    return "model.variant: must be full, intrinsic or extrinsic";
  if (m.freeze_rgb && m.freeze_depth && m.share_weights)
    return "model.freeze_rgb/freeze_depth: freezing both branches leaves only the heads; not an ablation of the paper";
  const auto& l = loss;
  for (double w : {l.lf, l.lxi, l.lq, l.lt, l.nll})
    if (!(w >= 0.0) || !std::isfinite(w)) return "loss: weights must be finite and >= 0";
  if (!(l.lq >= l.lt)) return "loss.lq: must be >= loss.lt (the paper penalises rotation more than translation)";
  if (!(l.smooth_l1_beta > 0)) return "loss.smooth_l1_beta: must be > 0";
  if (std::string e = labels.ranges.Check(); !e.empty()) return "labels: " + e;
  if (!(labels.ranges.f_px > 0 && labels.ranges.xi > 0 && labels.ranges.rot_deg > 0 && labels.ranges.trans_m > 0))
    return "labels: ranges must be > 0 (they scale the network outputs)";
  if (!(labels.max_depth_m > 0)) return "labels.max_depth_m: must be > 0";
  if (!(labels.scale_range > 0)) return "labels.scale_range: must be > 0";
  if (!(labels.rig_rot_deg >= 0 && labels.rig_rot_deg <= 10)) return "labels.rig_rot_deg: must be in [0, 10]";
  if (labels.image_margin_px < 0 || 2 * labels.image_margin_px >= std::min(model.input_width, model.input_height))
    return "labels.image_margin_px: must be >= 0 and leave part of the image";
  if (labels.labels_per_frame < 1 || labels.labels_per_frame > 10000) return "labels.labels_per_frame: must be in [1, 10000]";
  if (!(labels.believed_jitter_f_px >= 0 && labels.believed_jitter_f_px <= 500) ||
      !(labels.believed_jitter_xi >= 0 && labels.believed_jitter_xi <= 1))
    return "labels.believed_jitter: f_px must be in [0, 500] and xi in [0, 1]";
  if (!(labels.mirror_probability >= 0 && labels.mirror_probability <= 1))
    return "labels.mirror_probability: must be in [0, 1]";
  if (gates.sift_min_keypoints < 0) return "gates.sift_min_keypoints: must be >= 0";
  if (!(gates.iou_min >= 0 && gates.iou_min <= 1)) return "gates.iou_min: must be in [0, 1]";
  const auto& t = train;
  if (!(t.val_fraction >= 0 && t.val_fraction < 1)) return "train.val_fraction: must be in [0, 1)";
  if (t.batch_size < 1 || t.batch_size > 4096) return "train.batch_size: must be in [1, 4096]";
  if (t.epochs < 1) return "train.epochs: must be >= 1";
  if (t.max_steps < 0) return "train.max_steps: must be >= 0";
  if (!(t.lr > 0) || !std::isfinite(t.lr)) return "train.lr: must be > 0";
  if (!(t.weight_decay >= 0)) return "train.weight_decay: must be >= 0";
  if (!(t.photometric_jitter >= 0 && t.photometric_jitter < 1)) return "train.photometric_jitter: must be in [0, 1)";
  if (t.schedule != "cosine" && t.schedule != "step" && t.schedule != "constant")
    return "train.schedule: must be cosine, step or constant";
  if (t.warmup_steps < 0 || t.val_labels < 0 || t.checkpoint_every < 1)
    return "train.warmup_steps/val_labels/checkpoint_every: out of range";
  if (std::string e = CheckThreadCount("train.threads", t.threads); !e.empty()) return e;
  if (!std::isfinite(t.believed_f_offset_px) || !std::isfinite(t.believed_xi_offset) ||
      std::abs(t.believed_f_offset_px) > 1000 || std::abs(t.believed_xi_offset) > 2)
    return "train.believed_lens_offset: f_px must be within +-1000 and xi within +-2";
  return "";
}

NetConfig ParseNetConfig(const std::string& yaml_text, const std::string& where) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(where + ":" + std::to_string(e.mark.line + 1) + ": YAML: " + e.msg);
  }
  scenes_internal::CheckNoDuplicateKeys(root, where);
  NetConfig c;
  c.yaml = yaml_text;
  Reader r(root, "", where);
  r.Get("name", &c.name);
  {
    Reader m(r.Child("model"), "model.", where);
    auto& x = c.model;
    m.Get("resnet_depth", &x.resnet_depth);
    m.Get("width", &x.width);
    m.Get("input_width", &x.input_width);
    m.Get("input_height", &x.input_height);
    m.Get("trunk_stages", &x.trunk_stages);
    m.Get("corr_max_disp", &x.corr_max_disp);
    m.Get("corr_fine", &x.corr_fine);
    m.Get("head_channels", &x.head_channels);
    m.Get("fc_width", &x.fc_width);
    m.Get("pool_h", &x.pool_h);
    m.Get("pool_w", &x.pool_w);
    m.Get("share_weights", &x.share_weights);
    m.Get("modality_bn", &x.modality_bn);
    m.Get("freeze_rgb", &x.freeze_rgb);
    m.Get("freeze_depth", &x.freeze_depth);
    m.Get("variant", &x.variant);
    m.RejectUnknown();
  }
  {
    Reader l(r.Child("loss"), "loss.", where);
    auto& x = c.loss;
    l.Get("lf", &x.lf);
    l.Get("lxi", &x.lxi);
    l.Get("lq", &x.lq);
    l.Get("lt", &x.lt);
    l.Get("nll", &x.nll);
    l.Get("smooth_l1_beta", &x.smooth_l1_beta);
    l.RejectUnknown();
  }
  {
    Reader l(r.Child("labels"), "labels.", where);
    auto& x = c.labels;
    l.Get("f_px", &x.ranges.f_px);
    l.Get("xi", &x.ranges.xi);
    l.Get("rot_deg", &x.ranges.rot_deg);
    l.Get("trans_m", &x.ranges.trans_m);
    l.Get("max_depth_m", &x.max_depth_m);
    l.Get("labels_per_frame", &x.labels_per_frame);
    l.Get("scale_range", &x.scale_range);
    l.Get("rig_rot_deg", &x.rig_rot_deg);
    l.Get("image_margin_px", &x.image_margin_px);
    l.Get("fov_mask", &x.fov_mask);
    l.Get("mirror_probability", &x.mirror_probability);
    {
      Reader jr(l.Child("believed_jitter"), "labels.believed_jitter.", where);
      jr.Get("f_px", &x.believed_jitter_f_px);
      jr.Get("xi", &x.believed_jitter_xi);
      jr.RejectUnknown();
    }
    l.RejectUnknown();
  }
  {
    Reader g(r.Child("gates"), "gates.", where);
    g.Get("sift_min_keypoints", &c.gates.sift_min_keypoints);
    g.Get("iou_min", &c.gates.iou_min);
    g.Get("enabled", &c.gates.enabled);
    g.RejectUnknown();
  }
  {
    Reader t(r.Child("train"), "train.", where);
    auto& x = c.train;
    const YAML::Node sources = t.Child("sources");
    if (sources && !sources.IsNull()) {
      if (!sources.IsSequence()) t.Fail("train.sources", "must be a list");
      for (size_t i = 0; i < sources.size(); ++i) {
        NetDataSource s;
        if (sources[i].IsScalar()) {
          s.path = sources[i].as<std::string>();
        } else {
          Reader sr(sources[i], "train.sources[" + std::to_string(i) + "].", where);
          sr.Get("path", &s.path);
          sr.Get("frames", &s.frames);
          sr.RejectUnknown();
        }
        if (s.path.empty()) t.Fail("train.sources[" + std::to_string(i) + "].path", "must not be empty");
        x.sources.push_back(s);
      }
    }
    t.Get("val_fraction", &x.val_fraction);
    t.Get("batch_size", &x.batch_size);
    t.Get("epochs", &x.epochs);
    t.Get("max_steps", &x.max_steps);
    t.Get("lr", &x.lr);
    t.Get("weight_decay", &x.weight_decay);
    t.Get("photometric_jitter", &x.photometric_jitter);
    t.Get("schedule", &x.schedule);
    t.Get("warmup_steps", &x.warmup_steps);
    t.Get("val_labels", &x.val_labels);
    t.Get("threads", &x.threads);
    t.Get("checkpoint_every", &x.checkpoint_every);
    t.Get("seed", &x.seed);
    {
      Reader orr(t.Child("believed_lens_offset"), "train.believed_lens_offset.", where);
      orr.Get("f_px", &x.believed_f_offset_px);
      orr.Get("xi", &x.believed_xi_offset);
      orr.RejectUnknown();
    }
    t.RejectUnknown();
  }
  r.RejectUnknown();
  if (std::string e = c.Check(); !e.empty()) throw ConfigError(where + ": " + e);
  return c;
}

NetConfig LoadNetConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open the configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseNetConfig(ss.str(), path);
}

}  // namespace calica
