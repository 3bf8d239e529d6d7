#include "scenes/drift.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/random.h"
#include "core/yaml_fields.h"

namespace calica {

namespace {

using yaml_fields::LoadYamlMap;
using yaml_fields::Reader;
using yaml_fields::Writer;

constexpr double kDeg = M_PI / 180.0;

template <typename V>
void VisitMagnitudes(V& v, DriftMagnitudes& m) {
  v.Field("f_px", m.f_px, 0.0, 100.0);
  v.Field("xi", m.xi, 0.0, 0.48);
  v.Field("rot_deg", m.rot_deg, 0.0, 2.0);
  v.Field("trans_m", m.trans_m, 0.0, 0.2);
}

template <typename V>
void VisitComponent(V& v, DriftComponent& c) {
  VisitMagnitudes(v, c.magnitude);
  switch (c.kind) {
    case DriftKind::kRandomWalk: break;
    case DriftKind::kThermal: v.Field("period_s", c.period_s, 1.0, 1e6); break;
    case DriftKind::kShock: v.Field("frame", c.frame, -1, 100000000); break;
    case DriftKind::kRamp:
      v.Field("start_frame", c.start_frame, 0, 100000000);
      v.Field("end_frame", c.end_frame, -1, 100000000);
      break;
  }
}

std::optional<DriftKind> KindFromName(const std::string& name) {
  for (DriftKind k : {DriftKind::kRandomWalk, DriftKind::kThermal, DriftKind::kShock, DriftKind::kRamp})
    if (name == DriftKindName(k)) return k;
  return std::nullopt;
}

// A unit vector from a stream (uniform on the sphere).
Eigen::Vector3d RandomUnit(RandomStream* rng) {
  const double z = rng->Uniform(-1, 1), a = rng->Uniform(0, 2 * M_PI), r = std::sqrt(1 - z * z);
  return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
}

double Sign(RandomStream* rng) { return rng->Uniform() < 0.5 ? -1.0 : 1.0; }

// Reflects x into [-limit, limit].
double Reflect(double x, double limit) {
  if (limit <= 0) return 0.0;
  const double period = 4 * limit;
  double y = std::fmod(x + limit, period);
  if (y < 0) y += period;
  return y <= 2 * limit ? y - limit : 3 * limit - y;
}

}  // namespace

const char* DriftKindName(DriftKind kind) {
  switch (kind) {
    case DriftKind::kRandomWalk: return "random-walk";
    case DriftKind::kThermal: return "thermal";
    case DriftKind::kShock: return "shock";
    case DriftKind::kRamp: return "ramp";
  }
  return "?";
}

DriftComponent DefaultDriftComponent(DriftKind kind) {
  DriftComponent c;
  c.kind = kind;
  switch (kind) {
    case DriftKind::kRandomWalk: c.magnitude = {4.0, 0.004, 0.08, 0.006}; break;   // per sqrt(s)
    case DriftKind::kThermal: c.magnitude = {25.0, 0.01, 0.15, 0.0}; c.period_s = 60.0; break;
    case DriftKind::kShock: c.magnitude = {20.0, 0.0, 1.5, 0.08}; break;
    case DriftKind::kRamp: c.magnitude = {40.0, 0.05, 1.0, 0.05}; break;
  }
  return c;
}

Correction DriftDeviation::ToCorrection() const {
  Correction c;
  c.df = df;
  c.dxi = dxi;
  c.delta = Rigid3d(QuaternionFromRotationVector(rot), trans);
  return c;
}

DriftSpec ParseDriftSpec(const std::string& text, const std::string& source) {
  const YAML::Node root = LoadYamlMap(text, source, "'components'");
  DriftSpec spec;
  spec.name = source;
  Reader reader(root, source);
  reader.Section("limits", [&] { VisitMagnitudes(reader, spec.limits); });
  reader.MarkSeen("components");
  const YAML::Node list = YAML::Node(root)["components"];
  if (list) {
    if (!list.IsSequence()) reader.Throw(list, "components", "expected a list of {profile: ..., ...}");
    for (size_t i = 0; i < list.size(); ++i) {
      const YAML::Node item = list[i];
      const std::string key = "components[" + std::to_string(i) + "]";
      if (!item.IsMap()) reader.Throw(item, key, "expected a map with 'profile'");
      const YAML::Node profile = item["profile"];
      if (!profile || !profile.IsScalar()) reader.Throw(item, key + ".profile", "missing");
      const std::optional<DriftKind> kind = KindFromName(profile.Scalar());
      if (!kind)
        reader.Throw(profile, key + ".profile",
                     "value '" + profile.Scalar() + "' is not one of: random-walk, thermal, shock, ramp");
      DriftComponent c = DefaultDriftComponent(*kind);
      Reader item_reader(item, source, key);
      item_reader.MarkSeen("profile");
      VisitComponent(item_reader, c);
      item_reader.CheckNoUnknownKeys();
      spec.components.push_back(c);
    }
  }
  reader.CheckNoUnknownKeys();
  return spec;
}

DriftSpec LoadDriftSpec(const std::string& name) {
  auto ends_with = [&](const std::string& s) {
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  if (ends_with(".yaml") || ends_with(".yml")) {
    std::ifstream in(name);
    if (!in) throw InputError(name, "", "cannot open drift profile");
    std::stringstream buffer;
    buffer << in.rdbuf();
    return ParseDriftSpec(buffer.str(), name);
  }
  DriftSpec spec;
  spec.name = name;
  if (name == "none") return spec;
  std::stringstream parts(name);
  std::string part;
  while (std::getline(parts, part, '+')) {
    const std::optional<DriftKind> kind = KindFromName(part);
    if (!kind)
      throw ConfigError("--drift: unknown profile '" + part +
                        "' (none, random-walk, thermal, shock, ramp, sums like thermal+shock, or a .yaml file)");
    spec.components.push_back(DefaultDriftComponent(*kind));
  }
  return spec;
}

std::string DriftSpecYaml(const DriftSpec& spec) {
  DriftSpec s = spec;
  YAML::Emitter out;
  Writer writer(out);
  out << YAML::BeginMap;
  writer.Section("limits", [&] { VisitMagnitudes(writer, s.limits); });
  out << YAML::Key << "components" << YAML::Value << YAML::BeginSeq;
  for (DriftComponent& c : s.components) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "profile" << YAML::Value << DriftKindName(c.kind);
    VisitComponent(writer, c);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::vector<DriftDeviation> EvaluateDrift(const DriftSpec& spec, const Calibration& theta0, int frames,
                                          double period_s, uint64_t seed) {
  CALICA_CHECK(frames >= 0 && period_s > 0);
  std::vector<DriftDeviation> out(static_cast<size_t>(frames));
  const DriftMagnitudes& lim = spec.limits;
  for (size_t ci = 0; ci < spec.components.size(); ++ci) {
    const DriftComponent& c = spec.components[ci];
    const DriftMagnitudes& m = c.magnitude;
    RandomStream setup(seed, 0, ci, std::string("drift_setup_") + DriftKindName(c.kind));
    switch (c.kind) {
      case DriftKind::kRandomWalk: {
        // State in the 8 parameters, Gaussian increments of rate * sqrt(dt),
        // reflected at the limits; frame 0 starts at zero.
        double state[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        const double rate[8] = {m.f_px, m.xi, m.rot_deg * kDeg, m.rot_deg * kDeg, m.rot_deg * kDeg,
                                m.trans_m, m.trans_m, m.trans_m};
        const double bound[8] = {lim.f_px, lim.xi, lim.rot_deg * kDeg, lim.rot_deg * kDeg, lim.rot_deg * kDeg,
                                 lim.trans_m, lim.trans_m, lim.trans_m};
        for (int f = 0; f < frames; ++f) {
          if (f > 0) {
            RandomStream step(seed, static_cast<uint64_t>(f), ci, "drift_random_walk");
            for (int k = 0; k < 8; ++k) state[k] = Reflect(state[k] + rate[k] * std::sqrt(period_s) * step.Normal(), bound[k]);
          }
          DriftDeviation& d = out[f];
          d.df += state[0];
          d.dxi += state[1];
          d.rot += Eigen::Vector3d(state[2], state[3], state[4]);
          d.trans += Eigen::Vector3d(state[5], state[6], state[7]);
        }
        break;
      }
      case DriftKind::kThermal: {
        const double phase = setup.Uniform(0, 2 * M_PI);
        const double sf = Sign(&setup), sxi = Sign(&setup);
        const Eigen::Vector3d rot_axis = RandomUnit(&setup), trans_axis = RandomUnit(&setup);
        for (int f = 0; f < frames; ++f) {
          const double s = std::sin(2 * M_PI * f * period_s / c.period_s + phase) - std::sin(phase);  // 0 at frame 0
          DriftDeviation& d = out[f];
          d.df += 0.5 * sf * m.f_px * s;
          d.dxi += 0.5 * sxi * m.xi * s;
          d.rot += 0.5 * m.rot_deg * kDeg * s * rot_axis;
          d.trans += 0.5 * m.trans_m * s * trans_axis;
        }
        break;
      }
      case DriftKind::kShock:
      case DriftKind::kRamp: {
        const double sf = Sign(&setup), sxi = Sign(&setup);
        const Eigen::Vector3d rot_axis = RandomUnit(&setup), trans_axis = RandomUnit(&setup);
        int a = 0, b = 0;
        if (c.kind == DriftKind::kShock) {
          a = b = c.frame >= 0 ? c.frame : frames / 2;
        } else {
          a = c.start_frame;
          b = c.end_frame >= 0 ? c.end_frame : std::max(0, frames - 1);
        }
        for (int f = 0; f < frames; ++f) {
          double w = 0.0;
          if (f >= b) w = 1.0;
          else if (f > a) w = double(f - a) / double(b - a);
          if (c.kind == DriftKind::kShock) w = f >= a ? 1.0 : 0.0;
          DriftDeviation& d = out[f];
          d.df += w * sf * m.f_px;
          d.dxi += w * sxi * m.xi;
          d.rot += w * m.rot_deg * kDeg * rot_axis;
          d.trans += w * m.trans_m * trans_axis;
        }
        break;
      }
    }
  }
  // Clamp the sum to the limits (and keep xi* >= 0).
  for (DriftDeviation& d : out) {
    d.df = std::clamp(d.df, -lim.f_px, lim.f_px);
    d.dxi = std::clamp(d.dxi, std::max(-lim.xi, -theta0.xi), lim.xi);
    for (int k = 0; k < 3; ++k) {
      d.rot[k] = std::clamp(d.rot[k], -lim.rot_deg * kDeg, lim.rot_deg * kDeg);
      d.trans[k] = std::clamp(d.trans[k], -lim.trans_m, lim.trans_m);
    }
  }
  return out;
}

std::vector<Calibration> DriftedCalibrations(const DriftSpec& spec, const Calibration& theta0, int frames,
                                             double period_s, uint64_t seed) {
  std::vector<Calibration> out;
  out.reserve(static_cast<size_t>(std::max(0, frames)));
  for (const DriftDeviation& d : EvaluateDrift(spec, theta0, frames, period_s, seed))
    out.push_back(ApplyCorrection(theta0, d.ToCorrection()));
  return out;
}

}  // namespace calica
