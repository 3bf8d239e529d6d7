#include "scenes/drift.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <optional>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/random.h"
#include "core/units.h"
#include "core/yaml_fields.h"

namespace calica {

namespace {

using yaml_fields::LoadYamlMap;
using yaml_fields::Reader;
using yaml_fields::Writer;

template <typename V>
void VisitMagnitudes(V& v, DriftMagnitudes& m) {
  v.Field("f_px", m.f_px, 0.0, 100.0);
  v.Field("xi", m.xi, 0.0, 0.48);
  v.Field("rot_deg", m.rot_deg, 0.0, 2.0);
  v.Field("trans_m", m.trans_m, 0.0, 0.2);
}

// A unit vector from a stream (uniform on the sphere).
Eigen::Vector3d RandomUnit(RandomStream* rng) {
  const double z = rng->Uniform(-1, 1), a = rng->Uniform(0, 2 * kPi), r = std::sqrt(1 - z * z);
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

// ---------------------------------------------------------------------------
// The drift kinds: each one's own keys (beside the magnitudes every component
// has) and its profile function, which adds the component's deviation of
// frames 0 .. frames-1 to `out`.

// What a profile function reads besides its component: the limits, the
// seed, the component's index in the spec, the sequence and its setup
// stream RandomStream(seed, 0, component, "drift_setup_<name>").
struct DriftProfileContext {
  const DriftMagnitudes& limits;
  uint64_t seed;
  size_t component;
  int frames;
  double period_s;  // between frames [s]
  RandomStream* setup;
};

template <typename V>
void VisitNoKeys(V&, DriftComponent&) {}

// State in the 8 parameters, Gaussian increments of rate * sqrt(dt),
// reflected at the limits; frame 0 starts at zero.
void AddRandomWalk(const DriftComponent& c, const DriftProfileContext& ctx, std::vector<DriftDeviation>* out) {
  const DriftMagnitudes& m = c.magnitude;
  const DriftMagnitudes& lim = ctx.limits;
  double state[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  const double rate[8] = {m.f_px, m.xi, m.rot_deg * kRadPerDeg, m.rot_deg * kRadPerDeg, m.rot_deg * kRadPerDeg,
                          m.trans_m, m.trans_m, m.trans_m};
  const double bound[8] = {lim.f_px, lim.xi, lim.rot_deg * kRadPerDeg, lim.rot_deg * kRadPerDeg,
                           lim.rot_deg * kRadPerDeg, lim.trans_m, lim.trans_m, lim.trans_m};
  for (int f = 0; f < ctx.frames; ++f) {
    if (f > 0) {
      RandomStream step(ctx.seed, static_cast<uint64_t>(f), ctx.component, "drift_random_walk");
      for (int k = 0; k < 8; ++k)
        state[k] = Reflect(state[k] + rate[k] * std::sqrt(ctx.period_s) * step.Normal(), bound[k]);
    }
    DriftDeviation& d = (*out)[f];
    d.df += state[0];
    d.dxi += state[1];
    d.rot += Eigen::Vector3d(state[2], state[3], state[4]);
    d.trans += Eigen::Vector3d(state[5], state[6], state[7]);
  }
}

template <typename V>
void VisitThermal(V& v, DriftComponent& c) {
  v.Field("period_s", c.period_s, 1.0, 1e6);
}

// A/2 (sin(2 pi t / period + phase) - sin(phase)): 0 at frame 0, peak to
// peak A; signs of f and xi, rotation and translation axes and the phase
// from the setup stream.
void AddThermal(const DriftComponent& c, const DriftProfileContext& ctx, std::vector<DriftDeviation>* out) {
  const DriftMagnitudes& m = c.magnitude;
  RandomStream& setup = *ctx.setup;
  const double phase = setup.Uniform(0, 2 * kPi);
  const double sf = Sign(&setup), sxi = Sign(&setup);
  const Eigen::Vector3d rot_axis = RandomUnit(&setup), trans_axis = RandomUnit(&setup);
  for (int f = 0; f < ctx.frames; ++f) {
    const double s = std::sin(2 * kPi * f * ctx.period_s / c.period_s + phase) - std::sin(phase);  // 0 at frame 0
    DriftDeviation& d = (*out)[f];
    d.df += 0.5 * sf * m.f_px * s;
    d.dxi += 0.5 * sxi * m.xi * s;
    d.rot += 0.5 * m.rot_deg * kRadPerDeg * s * rot_axis;
    d.trans += 0.5 * m.trans_m * s * trans_axis;
  }
}

// The component's magnitudes times weight(f) in [0, 1], f and xi with seeded
// signs, rotation about and translation along seeded axes.
template <typename Weight>
void AddWeightedChange(const DriftComponent& c, const DriftProfileContext& ctx, Weight weight,
                       std::vector<DriftDeviation>* out) {
  const DriftMagnitudes& m = c.magnitude;
  RandomStream& setup = *ctx.setup;
  const double sf = Sign(&setup), sxi = Sign(&setup);
  const Eigen::Vector3d rot_axis = RandomUnit(&setup), trans_axis = RandomUnit(&setup);
  for (int f = 0; f < ctx.frames; ++f) {
    const double w = weight(f);
    DriftDeviation& d = (*out)[f];
    d.df += w * sf * m.f_px;
    d.dxi += w * sxi * m.xi;
    d.rot += w * m.rot_deg * kRadPerDeg * rot_axis;
    d.trans += w * m.trans_m * trans_axis;
  }
}

template <typename V>
void VisitShock(V& v, DriftComponent& c) {
  v.Field("frame", c.frame, -1, 100000000);
}

// A step at `frame` (-1: frames / 2).
void AddShock(const DriftComponent& c, const DriftProfileContext& ctx, std::vector<DriftDeviation>* out) {
  const int a = c.frame >= 0 ? c.frame : ctx.frames / 2;
  AddWeightedChange(c, ctx, [a](int f) { return f >= a ? 1.0 : 0.0; }, out);
}

template <typename V>
void VisitRamp(V& v, DriftComponent& c) {
  v.Field("start_frame", c.start_frame, 0, 100000000);
  v.Field("end_frame", c.end_frame, -1, 100000000);
}

// Linear from 0 at start_frame to 1 at end_frame (-1: the last frame),
// constant after.
void AddRamp(const DriftComponent& c, const DriftProfileContext& ctx, std::vector<DriftDeviation>* out) {
  const int a = c.start_frame;
  const int b = c.end_frame >= 0 ? c.end_frame : std::max(0, ctx.frames - 1);
  AddWeightedChange(c, ctx, [a, b](int f) {
    if (f >= b) return 1.0;
    if (f > a) return double(f - a) / double(b - a);
    return 0.0;
  }, out);
}

// One row per DriftKind, in enum order.
//
// Adding a drift kind is one row plus one test:
//   scenes/drift.h   the DriftKind value (at the end), any parameter of its
//                    own as a DriftComponent field (with its default), and
//                    its line in the profile list of the header comment;
//   scenes/drift.cc  its Visit function (its own keys), its profile function
//                    and its row here (name, magnitudes of a bare name);
//   tests/scenes/drift_test.cc  a test of its defining shape (the
//                    AllDriftKinds() loops there cover names, limits,
//                    determinism and the YAML round trip).
struct DriftKindRow {
  DriftKind kind;
  const char* name;           // --drift name, `profile:` value
  DriftMagnitudes magnitude;  // of a bare name (the kind's unit: rates per sqrt(s), amplitudes, steps)
  void (*read)(Reader& v, DriftComponent& c);  // the kind's own keys, read and written:
  void (*write)(Writer& v, DriftComponent& c);  // the two instantiations of one Visit function
  void (*add_profile)(const DriftComponent& c, const DriftProfileContext& ctx, std::vector<DriftDeviation>* out);
};

const DriftKindRow kDriftKinds[] = {
    {DriftKind::kRandomWalk, "random-walk", {4.0, 0.004, 0.08, 0.006}, VisitNoKeys<Reader>, VisitNoKeys<Writer>,
     AddRandomWalk},
    {DriftKind::kThermal, "thermal", {25.0, 0.01, 0.15, 0.0}, VisitThermal<Reader>, VisitThermal<Writer>, AddThermal},
    {DriftKind::kShock, "shock", {20.0, 0.0, 1.5, 0.08}, VisitShock<Reader>, VisitShock<Writer>, AddShock},
    {DriftKind::kRamp, "ramp", {40.0, 0.05, 1.0, 0.05}, VisitRamp<Reader>, VisitRamp<Writer>, AddRamp},
};

const DriftKindRow& DriftKindRowOf(DriftKind kind) {
  const size_t i = static_cast<size_t>(kind);
  CALICA_CHECK(i < std::size(kDriftKinds) && kDriftKinds[i].kind == kind);  // rows in enum order
  return kDriftKinds[i];
}

std::optional<DriftKind> KindFromName(const std::string& name) {
  for (const DriftKindRow& row : kDriftKinds)
    if (name == row.name) return row.kind;
  return std::nullopt;
}

// "random-walk, thermal, shock, ramp".
std::string KindNames() {
  std::string s;
  for (const DriftKindRow& row : kDriftKinds) s += (s.empty() ? "" : ", ") + std::string(row.name);
  return s;
}

// Every key of a component: the magnitudes, then the kind's own.
void VisitComponent(Reader& v, DriftComponent& c) {
  VisitMagnitudes(v, c.magnitude);
  DriftKindRowOf(c.kind).read(v, c);
}
void VisitComponent(Writer& v, DriftComponent& c) {
  VisitMagnitudes(v, c.magnitude);
  DriftKindRowOf(c.kind).write(v, c);
}

}  // namespace

const char* DriftKindName(DriftKind kind) { return DriftKindRowOf(kind).name; }

const std::vector<DriftKind>& AllDriftKinds() {
  static const std::vector<DriftKind> kinds = [] {
    std::vector<DriftKind> all;
    for (const DriftKindRow& row : kDriftKinds) all.push_back(row.kind);
    return all;
  }();
  return kinds;
}

DriftComponent DefaultDriftComponent(DriftKind kind) {
  DriftComponent c;
  c.kind = kind;
  c.magnitude = DriftKindRowOf(kind).magnitude;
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
                     "value '" + profile.Scalar() + "' is not one of: " + KindNames());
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
    return ParseDriftSpec(ReadFileBytes(name, "drift profile"), name);
  }
  DriftSpec spec;
  spec.name = name;
  if (name == "none") return spec;
  std::stringstream parts(name);
  std::string part;
  while (std::getline(parts, part, '+')) {
    const std::optional<DriftKind> kind = KindFromName(part);
    if (!kind)
      throw ConfigError("--drift: unknown profile '" + part + "' (none, " + KindNames() +
                        ", sums like thermal+shock, or a .yaml file)");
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
    RandomStream setup(seed, 0, ci, std::string("drift_setup_") + DriftKindName(c.kind));
    const DriftProfileContext context{lim, seed, ci, frames, period_s, &setup};
    DriftKindRowOf(c.kind).add_profile(c, context, &out);
  }
  // Clamp the sum to the limits (and keep xi* >= 0).
  for (DriftDeviation& d : out) {
    d.df = std::clamp(d.df, -lim.f_px, lim.f_px);
    d.dxi = std::clamp(d.dxi, std::max(-lim.xi, -theta0.xi), lim.xi);
    for (int k = 0; k < 3; ++k) {
      d.rot[k] = std::clamp(d.rot[k], -lim.rot_deg * kRadPerDeg, lim.rot_deg * kRadPerDeg);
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
