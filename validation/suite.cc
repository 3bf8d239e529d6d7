#include "validation/suite.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/units.h"
#include "core/yaml_fields.h"
#include "validation/gate_metrics.h"

namespace calica {

namespace {

namespace fs = std::filesystem;
using yaml_fields::LoadYamlMap;
using yaml_fields::Reader;

constexpr int64_t kMaxSeed = int64_t(1) << 53;  // exact in a JSON number

template <typename V>
void VisitScoring(V& v, ScoringOptions& o) {
  v.Field("warmup_frames", o.warmup_frames, 0, 100000);
  v.Field("shock_settle_frames", o.shock_settle_frames, 0, 100000);
  v.Field("settle_rot_deg", o.settle_rot_deg, 0.0, 10.0);
  v.Field("settle_trans_m", o.settle_trans_m, 0.0, 1.0);
  v.Field("settle_hold_frames", o.settle_hold_frames, 1, 100000);
  v.Field("false_alarm_fraction", o.false_alarm_fraction, 0.0, 1.0);
  v.Field("starved_window", o.starved_window, 1, 100000);
  v.Field("wall_min_fraction", o.wall_min_fraction, 0.0, 1.0);
}

// The tracker's options through their one field list (calica/tracker/tracker.h):
// the YAML type by the Reader, the domain by the tracker's own rule, the
// message at the key's line.
struct TrackerFieldReader {
  Reader& r;
  void Real(const char* name, double& value, TrackerOptionDomain domain) {
    double read = value;
    r.Field(name, read, std::numeric_limits<double>::lowest(), std::numeric_limits<double>::max());
    if (const std::string e = TrackerOptionError(domain, read); !e.empty()) r.Fail(name, e);
    value = read;
  }
  void Count(const char* name, int& value, int min) {
    int read = value;
    r.Field(name, read, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
    if (const std::string e = TrackerCountError(min, read); !e.empty()) r.Fail(name, e);
    value = read;
  }
  void Flag(const char* name, bool& value) { r.Field(name, value); }
};

// The reason of an InputError without its "path:line: " prefix.
std::string ReasonOf(const InputError& e) {
  const std::string what = e.what();
  const size_t prefix = e.path().size() + (e.location().empty() ? 0 : e.location().size() + 1) + 2;
  return prefix <= what.size() ? what.substr(prefix) : what;
}

std::string Resolve(const std::string& base_dir, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute() || base_dir.empty()) return path;
  return (fs::path(base_dir) / path).lexically_normal().string();
}

bool LooksLikeFile(const std::string& name) {
  auto ends = [&](const std::string& s) { return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0; };
  return ends(".yaml") || ends(".yml") || name.find('/') != std::string::npos;
}

// thresholds: {section: {metric: limit or ~}} onto `out` (~ removes).
void ReadMetricMap(Reader& r, const YAML::Node& node, const std::string& key, bool allow_null,
                   std::map<std::string, double>* out) {
  if (!node.IsMap()) r.Throw(node, key, "expected a map {single_pass: {...}, tracking: {...}, robustness: {...}}");
  for (const auto& section : node) {
    const std::string sname = section.first.Scalar();
    if (sname != "single_pass" && sname != "tracking" && sname != "robustness")
      r.Throw(section.first, key + "." + sname, "unknown section (known: single_pass, tracking, robustness)");
    if (!section.second.IsMap()) r.Throw(section.second, key + "." + sname, "expected a map of metric: value");
    for (const auto& m : section.second) {
      const std::string metric = sname + "." + m.first.Scalar();
      const std::string where = key + "." + metric;
      if (!FindGateMetric(metric)) {
        std::string known;
        for (const ReportMetric* g : GateMetrics())
          if (g->section() == sname) known += (known.empty() ? "" : ", ") + g->name();
        r.Throw(m.first, where, "unknown metric (known in " + sname + ": " + known + ")");
      }
      if (m.second.IsNull()) {
        if (!allow_null) r.Throw(m.second, where, "expected a number");
        out->erase(metric);
        continue;
      }
      double value = 0;
      if (!m.second.IsScalar() || !YAML::convert<double>::decode(m.second, value) || !std::isfinite(value))
        r.Throw(m.second, where, "expected a finite number" + std::string(allow_null ? " or ~" : ""));
      if (value < 0) r.Throw(m.second, where, "must be >= 0 (every gated metric is an error, lower is better)");
      (*out)[metric] = value;
    }
  }
}

// The keys shared by `defaults` and each scenario. `node` is the map being read.
void VisitCommon(Reader& r, const YAML::Node& node, Scenario* s) {
  r.Field("frames", s->frames, 1, 1000000);
  r.Field("camera_scale", s->camera_scale, 0.05, 4.0);
  r.MarkSeen("lidar");
  if (const YAML::Node l = node["lidar"]) {
    if (!l.IsScalar()) r.Throw(l, "lidar", "expected a Lidar table name or .yaml file");
    s->lidar = l.Scalar();
  }
  r.Section("scoring", [&] { VisitScoring(r, s->scoring); });
  r.Section("tracker", [&] {
    TrackerFieldReader tracker{r};
    VisitTrackerOptions(tracker, s->tracker);
  });
  r.Section("refine", [&] {
    r.Field("enabled", s->refine.enabled);
    r.Field("window", s->refine.window, 1, 100);
    r.Field("every", s->refine.every, 1, 1000);
  });
  r.MarkSeen("thresholds");
  if (const YAML::Node t = node["thresholds"]) ReadMetricMap(r, t, "thresholds", true, &s->thresholds);
}

DriftSpec ReadDrift(Reader& r, const YAML::Node& node, const std::string& source, const std::string& base_dir,
                    std::string* name) {
  if (node.IsScalar()) {
    *name = node.Scalar();
    const std::string path = LooksLikeFile(*name) ? Resolve(base_dir, *name) : *name;
    try {
      return LoadDriftSpec(path);
    } catch (const ConfigError& e) {
      r.Throw(node, "drift", e.what());
    }
  }
  if (!node.IsMap()) r.Throw(node, "drift", "expected a profile name, a .yaml file or {limits: ..., components: [...]}");
  *name = "inline";
  YAML::Emitter out;
  out << node;
  try {
    DriftSpec spec = ParseDriftSpec(out.c_str(), source);
    spec.name = "inline";
    return spec;
  } catch (const InputError& e) {
    r.Throw(node, "drift", ReasonOf(e));
  }
}

void ApplyRigOverrides(Scenario* s) {
  Calibration& c = s->description.rig.theta0;
  if (s->camera_scale != 1.0) {
    // Same field of view: pixel centres keep their place ((u + 0.5) scales).
    const double k = s->camera_scale;
    const int w = std::max(16, static_cast<int>(std::lround(c.width * k)));
    const int h = std::max(16, static_cast<int>(std::lround(c.height * k)));
    const double kx = double(w) / c.width, ky = double(h) / c.height;
    c.f *= kx;
    c.cx = (c.cx + 0.5) * kx - 0.5;
    c.cy = (c.cy + 0.5) * ky - 0.5;
    c.width = w;
    c.height = h;
  }
  if (!s->lidar.empty()) s->description.rig.lidar = s->lidar;
}

void ReadSimKeys(Reader& r, const YAML::Node& item, const std::string& source, const std::string& base_dir,
                 Scenario* s) {
  r.MarkSeen("scene");
  const YAML::Node scene = item["scene"];
  if (!scene || !scene.IsScalar() || scene.Scalar().empty())
    r.Throw(scene ? scene : item, "scene", "missing; a shipped scene name or a .yaml file");
  s->scene = scene.Scalar();
  try {
    s->description = LoadSceneDescription(LooksLikeFile(s->scene) ? Resolve(base_dir, s->scene) : s->scene);
  } catch (const ConfigError& e) {
    r.Throw(scene, "scene", e.what());
  }
  r.MarkSeen("drift");
  if (const YAML::Node d = item["drift"]) s->drift = ReadDrift(r, d, source, base_dir, &s->drift_name);
}

void ReadKittiKeys(Reader& r, const YAML::Node& item, const std::string& source, const std::string& prefix,
                   Scenario* s) {
  r.MarkSeen("data");
  if (const YAML::Node d = item["data"]) {
    if (!d.IsScalar()) r.Throw(d, "data", "expected a folder path (\"\" = the default KITTI root)");
    s->data = d.Scalar();
  }
  r.MarkSeen("kitti_frames");
  const YAML::Node frames = item["kitti_frames"];
  if (!frames || !frames.IsSequence() || frames.size() == 0)
    r.Throw(frames ? frames : item, "kitti_frames", "expected a non-empty list like [object/training/000000, ...]");
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string key = "kitti_frames[" + std::to_string(i) + "]";
    if (!frames[i].IsScalar() || frames[i].Scalar().find('/') == std::string::npos)
      r.Throw(frames[i], key, "expected FOLDER/FRAME_ID relative to the KITTI root");
    s->kitti_frames.push_back(frames[i].Scalar());
  }
  r.Field("protocol", s->protocol, {"paper", "loop"});
  r.Field("deviation_scale", s->deviation_scale, 0.0, 1.0);
  if (s->refine.enabled && s->protocol != "loop")
    r.Throw(item["refine"] ? item["refine"] : item, "refine",
            "refinement needs the images as recorded: set protocol: loop (the paper protocol re-distorts them)");
  r.MarkSeen("deviations");
  const YAML::Node dev = item["deviations"];
  if (!dev) return;
  if (dev.IsScalar()) {
    r.Field("deviations", s->deviations_per_frame, 1, 100000);
    return;
  }
  if (!dev.IsSequence() || dev.size() == 0) r.Throw(dev, "deviations", "expected a count or a non-empty list of deviations");
  for (size_t i = 0; i < dev.size(); ++i) {
    const std::string key = "deviations[" + std::to_string(i) + "]";
    if (!dev[i].IsMap()) r.Throw(dev[i], key, "expected {f_px, xi, rot_deg: [3], trans_m: [3]}");
    Reader dr(dev[i], source, prefix + "." + key);
    InjectedDeviation d;
    dr.Field("f_px", d.f_px, -1000.0, 1000.0);
    dr.Field("xi", d.xi, -5.0, 5.0);
    dr.Field("rot_deg", d.rot_deg, -90.0, 90.0);
    dr.Field("trans_m", d.trans_m, -10.0, 10.0);
    dr.CheckNoUnknownKeys();
    s->deviations.push_back(d);
  }
}

bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') return false;
  return true;
}

}  // namespace

const char* ScenarioKindName(ScenarioKind kind) { return kind == ScenarioKind::kKitti ? "kitti" : "sim"; }

Correction InjectedDeviation::ToCorrection() const {
  Correction c;
  c.df = f_px;
  c.dxi = xi;
  c.delta = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(rot_deg[0], rot_deg[1], rot_deg[2]) * kRadPerDeg),
                    Eigen::Vector3d(trans_m[0], trans_m[1], trans_m[2]));
  return c;
}

double BaselineTolerances::Allowed(const std::string& metric, double old) const {
  double absolute_tol = 0;
  if (auto it = absolute.find(metric); it != absolute.end()) absolute_tol = it->second;
  else if (const ReportMetric* m = FindGateMetric(metric)) absolute_tol = *m->default_tolerance;
  return std::max(relative * std::abs(old), absolute_tol);
}

Suite ParseSuite(const std::string& text, const std::string& source, const std::string& base_dir) {
  const YAML::Node root = LoadYamlMap(text, source, "'scenarios'");
  Suite suite;
  suite.path = source;
  suite.text = text;
  suite.name = fs::path(source).stem().string();
  Reader r(root, source);
  r.Field("name", suite.name);
  int64_t seed = 1;
  r.Field("seed", seed, int64_t(0), kMaxSeed);
  suite.seed = static_cast<uint64_t>(seed);

  Scenario defaults;
  defaults.seed = suite.seed;
  r.Section("defaults", [&] { VisitCommon(r, root["defaults"], &defaults); });
  r.Section("tolerances", [&] {
    r.Field("relative", suite.tolerances.relative, 0.0, 100.0);
    r.MarkSeen("absolute");
    if (const YAML::Node a = root["tolerances"]["absolute"]) ReadMetricMap(r, a, "absolute", false, &suite.tolerances.absolute);
  });

  r.MarkSeen("scenarios");
  const YAML::Node list = root["scenarios"];
  if (!list || !list.IsSequence() || list.size() == 0)
    r.Throw(list ? list : root, "scenarios", "expected a non-empty list of scenarios");
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node item = list[i];
    const std::string key = "scenarios[" + std::to_string(i) + "]";
    if (!item.IsMap()) r.Throw(item, key, "expected a map with 'name' and 'scene' (or kind: kitti)");
    Scenario s = defaults;
    s.line = yaml_fields::LineNumber(item);
    Reader sr(item, source, key);
    sr.MarkSeen("name");
    if (!item["name"] || !item["name"].IsScalar() || !ValidName(item["name"].Scalar()))
      sr.Throw(item["name"] ? item["name"] : item, "name", "missing or not 1-64 characters of [A-Za-z0-9_.-]");
    s.name = item["name"].Scalar();
    if (!names.insert(s.name).second) sr.Throw(item["name"], "name", "duplicate scenario name '" + s.name + "'");
    std::string kind = "sim";
    sr.Field("kind", kind, {"sim", "kitti"});
    s.kind = kind == "kitti" ? ScenarioKind::kKitti : ScenarioKind::kSim;
    int64_t scenario_seed = static_cast<int64_t>(s.seed);
    sr.Field("seed", scenario_seed, int64_t(0), kMaxSeed);
    s.seed = static_cast<uint64_t>(scenario_seed);
    VisitCommon(sr, item, &s);
    if (s.kind == ScenarioKind::kSim) {
      ReadSimKeys(sr, item, source, base_dir, &s);
      ApplyRigOverrides(&s);
    } else {
      ReadKittiKeys(sr, item, source, key, &s);
      if (!s.data.empty()) s.data = Resolve(base_dir, s.data);
    }
    sr.CheckNoUnknownKeys();
    if (const std::string e = s.tracker.Check(); !e.empty()) sr.Throw(item["tracker"] ? item["tracker"] : item, "tracker", e);
    suite.scenarios.push_back(std::move(s));
  }
  r.CheckNoUnknownKeys();
  return suite;
}

Suite LoadSuite(const std::string& path) {
  const std::string text = ReadFileBytes(path);
  return ParseSuite(text, path, fs::path(path).parent_path().string());
}

std::string DefaultKittiRoot(const std::string& fallback) {
  const char* env = std::getenv("KITTI_ROOT");
  return env && *env ? std::string(env) : fallback;
}

}  // namespace calica
