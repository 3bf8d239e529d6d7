#include "calica/net/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/threads.h"
#include "core/yaml_fields.h"

namespace calica {
namespace {

using yaml_fields::Reader;

// The keys of each section, in file order. Ranges are NetConfig::Check()'s
// (one place, also for configs built in code), so the fields carry none.

template <typename V>
void VisitModel(V& v, NetModelConfig& x) {
  v.Field("resnet_depth", x.resnet_depth);
  v.Field("width", x.width);
  v.Field("input_width", x.input_width);
  v.Field("input_height", x.input_height);
  v.Field("trunk_stages", x.trunk_stages);
  v.Field("corr_max_disp", x.corr_max_disp);
  v.Field("corr_fine", x.corr_fine);
  v.Field("head_channels", x.head_channels);
  v.Field("fc_width", x.fc_width);
  v.Field("pool_h", x.pool_h);
  v.Field("pool_w", x.pool_w);
  v.Field("share_weights", x.share_weights);
  v.Field("modality_bn", x.modality_bn);
  v.Field("freeze_rgb", x.freeze_rgb);
  v.Field("freeze_depth", x.freeze_depth);
  v.Field("variant", x.variant);
}

template <typename V>
void VisitLoss(V& v, NetLossConfig& x) {
  v.Field("lf", x.lf);
  v.Field("lxi", x.lxi);
  v.Field("lq", x.lq);
  v.Field("lt", x.lt);
  v.Field("nll", x.nll);
  v.Field("smooth_l1_beta", x.smooth_l1_beta);
}

template <typename V>
void VisitLabels(V& v, NetLabelConfig& x) {
  v.Field("f_px", x.ranges.f_px);
  v.Field("xi", x.ranges.xi);
  v.Field("rot_deg", x.ranges.rot_deg);
  v.Field("trans_m", x.ranges.trans_m);
  v.Field("max_depth_m", x.max_depth_m);
  v.Field("labels_per_frame", x.labels_per_frame);
  v.Field("scale_range", x.scale_range);
  v.Field("rig_rot_deg", x.rig_rot_deg);
  v.Field("image_margin_px", x.image_margin_px);
  v.Field("fov_mask", x.fov_mask);
  v.Field("mirror_probability", x.mirror_probability);
  v.Field("loop_fraction", x.loop_fraction);
  v.Section("believed_jitter", [&] {
    v.Field("f_px", x.believed_jitter_f_px);
    v.Field("xi", x.believed_jitter_xi);
  });
}

template <typename V>
void VisitUncertainty(V& v, NetUncertaintyConfig& x) {
  v.Section("sigma_scale", [&] {
    v.Field("scale", x.scale);
    v.Field("xi", x.xi);
    v.Field("rot", x.rot);
    v.Field("trans", x.trans);
  });
}

template <typename V>
void VisitGates(V& v, NetGateConfig& x) {
  v.Field("sift_min_keypoints", x.sift_min_keypoints);
  v.Field("iou_min", x.iou_min);
  v.Field("enabled", x.enabled);
}

// train.sources: a list of paths or {path, frames} maps.
void ReadSources(Reader& r, std::vector<NetDataSource>* sources) {
  const YAML::Node list = r.Raw("sources");
  if (!list || list.IsNull()) return;
  if (!list.IsSequence()) r.Throw(list, "sources", "must be a list");
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node item = list[i];
    const std::string key = r.KeyPath("sources[" + std::to_string(i) + "]");
    NetDataSource s;
    if (item.IsScalar()) {
      s.path = item.Scalar();
    } else {
      if (!item.IsMap()) r.Throw(item, "sources[" + std::to_string(i) + "]", "expected a path or {path, frames, weight}");
      Reader sr(item, r.source(), key);
      sr.Field("path", s.path);
      sr.Field("frames", s.frames);
      sr.Field("weight", s.weight);
      sr.CheckNoUnknownKeys();
    }
    if (s.path.empty()) r.Throw(item, "sources[" + std::to_string(i) + "].path", "must not be empty");
    if (!(s.weight > 0 && s.weight <= 1000)) r.Throw(item, "sources[" + std::to_string(i) + "].weight", "must be in (0, 1000]");
    sources->push_back(s);
  }
}

void ReadTrain(Reader& v, NetTrainConfig& x) {
  ReadSources(v, &x.sources);
  v.Field("val_fraction", x.val_fraction);
  v.Field("batch_size", x.batch_size);
  v.Field("epochs", x.epochs);
  v.Field("max_steps", x.max_steps);
  v.Field("lr", x.lr);
  v.Field("weight_decay", x.weight_decay);
  v.Field("photometric_jitter", x.photometric_jitter);
  v.Section("camera_realism", [&] {
    v.Field("blur_px", x.camera_realism.blur_px);
    v.Field("vignetting", x.camera_realism.vignetting);
    v.Field("gamma", x.camera_realism.gamma);
    v.Field("colour", x.camera_realism.colour);
    v.Field("noise", x.camera_realism.noise);
    v.Field("fraction", x.camera_realism.fraction);
  });
  v.Field("schedule", x.schedule);
  v.Field("warmup_steps", x.warmup_steps);
  v.Field("val_labels", x.val_labels);
  v.Field("threads", x.threads);
  v.Field("checkpoint_every", x.checkpoint_every);
  v.Field("seed", x.seed);
  v.Section("believed_lens_offset", [&] {
    v.Field("f_px", x.believed_f_offset_px);
    v.Field("xi", x.believed_xi_offset);
  });
}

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
  if (!(labels.loop_fraction >= 0 && labels.loop_fraction <= 1)) return "labels.loop_fraction: must be in [0, 1]";
  for (double u : {uncertainty.scale, uncertainty.xi, uncertainty.rot, uncertainty.trans})
    if (!(u > 0 && u <= 1000)) return "uncertainty.sigma_scale: factors must be in (0, 1000]";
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
  {
    const auto& c = t.camera_realism;
    if (!(c.blur_px >= 0 && c.blur_px <= 3) || !(c.vignetting >= 0 && c.vignetting <= 0.9) ||
        !(c.gamma >= 0 && c.gamma <= 1) || !(c.colour >= 0 && c.colour <= 0.5) || !(c.noise >= 0 && c.noise <= 0.2) ||
        !(c.fraction >= 0 && c.fraction <= 1))
      return "train.camera_realism: blur_px in [0, 3], vignetting in [0, 0.9], gamma in [0, 1], colour in [0, 0.5], noise in "
             "[0, 0.2], fraction in [0, 1]";
  }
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
  NetConfig c;
  c.yaml = yaml_text;
  try {
    // An empty text, and a section given without keys, mean the defaults.
    const YAML::Node root = yaml_fields::LoadYamlDocument(yaml_text, where);
    if (!root.IsNull() && !root.IsMap()) throw InputError(where, "", "expected a YAML map of options");
    Reader r(root, where);
    r.AllowNullSections();
    r.Field("name", c.name);
    r.Section("model", [&] { VisitModel(r, c.model); });
    r.Section("loss", [&] { VisitLoss(r, c.loss); });
    r.Section("labels", [&] { VisitLabels(r, c.labels); });
    r.Section("gates", [&] { VisitGates(r, c.gates); });
    r.Section("uncertainty", [&] { VisitUncertainty(r, c.uncertainty); });
    r.Section("train", [&] { ReadTrain(r, c.train); });
    r.CheckNoUnknownKeys();
  } catch (const InputError& e) {
    throw ConfigError(e.what());  // "FILE:LINE: key 'a.b': reason"
  }
  if (std::string e = c.Check(); !e.empty()) throw ConfigError(where + ": " + e);
  return c;
}

NetConfig LoadNetConfig(const std::string& path) {
  std::string text;
  try {
    text = ReadFileBytes(path, "the configuration file");
  } catch (const InputError& e) {
    throw ConfigError(e.what());  // the configuration's contract: ConfigError
  }
  return ParseNetConfig(text, path);
}

}  // namespace calica
