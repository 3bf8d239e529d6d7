#include "scenes/street_kit.h"

#include <cmath>

namespace calica::scenes_internal {

namespace {

Material Make(const std::string& name, TextureKind kind, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
              float scale, float lidar_reflectivity, uint64_t seed) {
  Material m;
  m.name = name;
  m.texture = kind;
  m.albedo = a;
  m.albedo2 = b;
  m.scale = scale;
  m.lidar_reflectivity = lidar_reflectivity;
  m.seed = seed;
  return m;
}

}  // namespace

Palette AddPalette(SceneBuilder* b, const SceneDescription& d, uint64_t seed) {
  auto key = [seed](const char* purpose) { return HashKey(seed, 0, 0, HashPurpose(purpose)); };
  Palette p;
  Material asphalt = Make("asphalt", TextureKind::kAsphalt, {0.16f, 0.16f, 0.17f}, {0, 0, 0}, 1.0f, 0.12f, key("asphalt"));
  asphalt.contrast = static_cast<float>(d.road.asphalt_contrast);
  p.asphalt = b->AddMaterial(asphalt);
  Material white = Make("lane_white", TextureKind::kLanePaint, {0.85f, 0.85f, 0.82f}, {0, 0, 0}, 1.0f, 0.6f, 0);
  white.retroreflective = true;
  p.lane_white = b->AddMaterial(white);
  Material yellow = Make("lane_yellow", TextureKind::kLanePaint, {0.85f, 0.7f, 0.15f}, {0, 0, 0}, 1.0f, 0.55f, 0);
  yellow.retroreflective = true;
  p.lane_yellow = b->AddMaterial(yellow);
  p.sidewalk = b->AddMaterial(
      Make("sidewalk", TextureKind::kConcrete, {0.55f, 0.54f, 0.5f}, {0.3f, 0.3f, 0.28f}, 0.5f, 0.3f, key("sidewalk")));
  p.curb = b->AddMaterial(Make("curb", TextureKind::kConcrete, {0.65f, 0.64f, 0.6f}, {0.4f, 0.4f, 0.38f}, 0.33f, 0.35f,
                               key("curb")));
  p.grass = b->AddMaterial(
      Make("grass", TextureKind::kVegetation, {0.22f, 0.38f, 0.12f}, {0, 0, 0}, 0.6f, 0.45f, key("grass")));
  p.car_glass = b->AddMaterial(Make("car_glass", TextureKind::kFlat, {0.06f, 0.08f, 0.1f}, {0, 0, 0}, 1.0f, 0.05f, 0));
  p.tyre = b->AddMaterial(Make("tyre", TextureKind::kFlat, {0.04f, 0.04f, 0.04f}, {0, 0, 0}, 1.0f, 0.05f, 0));
  p.bark = b->AddMaterial(
      Make("bark", TextureKind::kVegetation, {0.3f, 0.22f, 0.14f}, {0, 0, 0}, 0.2f, 0.3f, key("bark")));
  p.foliage = b->AddMaterial(
      Make("foliage", TextureKind::kVegetation, {0.16f, 0.34f, 0.1f}, {0, 0, 0}, 0.25f, 0.5f, key("foliage")));
  p.metal = b->AddMaterial(Make("metal", TextureKind::kFlat, {0.45f, 0.47f, 0.5f}, {0, 0, 0}, 1.0f, 0.4f, 0));
  Material red = Make("sign_red", TextureKind::kFlat, {0.7f, 0.08f, 0.06f}, {0, 0, 0}, 1.0f, 0.7f, 0);
  red.retroreflective = true;
  p.sign_red = b->AddMaterial(red);
  Material blue = Make("sign_blue", TextureKind::kFlat, {0.05f, 0.2f, 0.6f}, {0, 0, 0}, 1.0f, 0.7f, 0);
  blue.retroreflective = true;
  p.sign_blue = b->AddMaterial(blue);
  Material sw = Make("sign_white", TextureKind::kFlat, {0.9f, 0.9f, 0.9f}, {0, 0, 0}, 1.0f, 0.8f, 0);
  sw.retroreflective = true;
  p.sign_white = b->AddMaterial(sw);
  p.terrain = b->AddMaterial(
      Make("terrain", TextureKind::kVegetation, {0.3f, 0.36f, 0.2f}, {0, 0, 0}, 8.0f, 0.4f, key("terrain")));
  p.gravel = b->AddMaterial(
      Make("gravel", TextureKind::kAsphalt, {0.4f, 0.38f, 0.34f}, {0, 0, 0}, 0.5f, 0.3f, key("gravel")));
  const Eigen::Vector3f paints[6] = {{0.6f, 0.05f, 0.05f}, {0.05f, 0.12f, 0.45f}, {0.75f, 0.75f, 0.75f},
                                     {0.08f, 0.08f, 0.08f}, {0.5f, 0.5f, 0.52f},  {0.1f, 0.35f, 0.2f}};
  for (int i = 0; i < 6; ++i)
    p.car_paint[i] = b->AddMaterial(Make("car_paint_" + std::to_string(i), TextureKind::kCarPaint, paints[i],
                                         {0, 0, 0}, 1.0f, 0.5f, 0));
  return p;
}

double CarriagewayHalfWidth(const RoadParams& road) { return road.lanes_per_direction * road.lane_width_m; }

double ForwardLaneCenterY(const RoadParams& road, int lane) {
  return -CarriagewayHalfWidth(road) + (lane + 0.5) * road.lane_width_m;
}

void AddLaneLine(SceneBuilder* b, int material, double x0, double x1, double y, double width, double dash, double gap,
                 double phase) {
  Mesh* m = b->NewMesh("lane_line", material);
  const float z = 0.004f, hw = static_cast<float>(width / 2);
  const double period = gap > 0 ? dash + gap : 0.0;
  for (double x = x0 - phase; x < x1; x += (period > 0 ? period : x1 - x0 + 1)) {
    const double a = std::max(x, x0), e = std::min(period > 0 ? x + dash : x1, x1);
    if (e <= a) continue;
    AddMetricQuad(m, {float(a), float(y) - hw, z}, {float(e), float(y) - hw, z}, {float(e), float(y) + hw, z},
                  {float(a), float(y) + hw, z}, {float(a), float(y)});
  }
}

double AddStreet(SceneBuilder* b, const Palette& p, const RoadParams& road, double x0, double x1,
                 double extra_half_width) {
  const double half = CarriagewayHalfWidth(road) + extra_half_width;
  const float fx0 = float(x0), fx1 = float(x1), fh = float(half);
  Mesh* asphalt = b->NewMesh("road", p.asphalt);
  auto xy = [](float x, float y) { return Eigen::Vector2f(x, y); };
  AddQuad(asphalt, {fx0, -fh, 0}, {fx1, -fh, 0}, {fx1, fh, 0}, {fx0, fh, 0}, xy(fx0, -fh), xy(fx1, -fh), xy(fx1, fh),
          xy(fx0, fh));
  // Centre line (dashed for one lane per direction, double solid otherwise),
  // lane separators dashed, edge lines solid.
  if (road.lanes_per_direction == 1) {
    AddLaneLine(b, p.lane_white, x0, x1, 0.0, 0.12, road.dash_length_m, road.dash_gap_m);
  } else {
    AddLaneLine(b, p.lane_yellow, x0, x1, -0.1, 0.1, 0, 0);
    AddLaneLine(b, p.lane_yellow, x0, x1, 0.1, 0.1, 0, 0);
  }
  for (int k = 1; k < road.lanes_per_direction; ++k) {
    const double y = k * road.lane_width_m;
    AddLaneLine(b, p.lane_white, x0, x1, y, 0.12, road.dash_length_m, road.dash_gap_m);
    AddLaneLine(b, p.lane_white, x0, x1, -y, 0.12, road.dash_length_m, road.dash_gap_m);
  }
  const double edge = CarriagewayHalfWidth(road) - 0.25;
  AddLaneLine(b, p.lane_white, x0, x1, edge, 0.15, 0, 0);
  AddLaneLine(b, p.lane_white, x0, x1, -edge, 0.15, 0, 0);
  if (road.sidewalk_width_m <= 0) return half;
  const float curb_w = 0.2f, ch = float(road.curb_height_m), sw = float(road.sidewalk_width_m);
  for (int side : {-1, 1}) {
    const float y_in = side * fh, y_curb = side * (fh + curb_w), y_out = side * (fh + curb_w + sw);
    Mesh* curb = b->NewMesh("curb", p.curb);
    AddBox(curb, Eigen::AlignedBox3f(Eigen::Vector3f(fx0, std::min(y_in, y_curb), 0),
                                     Eigen::Vector3f(fx1, std::max(y_in, y_curb), ch)),
           false);
    Mesh* walk = b->NewMesh("sidewalk", p.sidewalk);
    AddBox(walk, Eigen::AlignedBox3f(Eigen::Vector3f(fx0, std::min(y_curb, y_out), 0),
                                     Eigen::Vector3f(fx1, std::max(y_curb, y_out), ch - 0.02f)),
           false);
  }
  return half + curb_w + sw;
}

void AddCar(SceneBuilder* b, const Palette& p, const Eigen::Vector3f& g, float yaw, RandomStream* rng) {
  const int id = b->NewObjectId();
  const float length = float(rng->Uniform(3.9, 4.8)), width = float(rng->Uniform(1.7, 1.9));
  const int paint = p.car_paint[rng->NextU64() % 6];
  const Eigen::Vector2f fwd(std::cos(yaw), std::sin(yaw));
  auto at = [&](float along, float z) { return Eigen::Vector3f(g.x() + fwd.x() * along, g.y() + fwd.y() * along, z); };
  Mesh* body = b->NewMesh("car_body", paint, id);
  AddBox(body, at(0, 0.65f), {length / 2, width / 2, 0.35f}, yaw);
  Mesh* cabin = b->NewMesh("car_cabin", p.car_glass, id);
  AddBox(cabin, at(-0.15f * length, 1.25f), {0.27f * length, width / 2 - 0.08f, 0.25f}, yaw, false);
  Mesh* roof = b->NewMesh("car_roof", paint, id);
  AddBox(roof, at(-0.15f * length, 1.52f), {0.25f * length, width / 2 - 0.1f, 0.02f}, yaw);
  Mesh* tyres = b->NewMesh("car_tyres", p.tyre, id);
  const Eigen::Vector2f left(-fwd.y(), fwd.x());
  for (float sa : {-0.33f, 0.33f}) {
    for (float sl : {-1.0f, 1.0f}) {
      const Eigen::Vector3f c = at(sa * length, 0.32f) +
                                Eigen::Vector3f(left.x(), left.y(), 0) * (sl * (width / 2 - 0.12f));
      AddBox(tyres, c, {0.32f, 0.13f, 0.32f}, yaw);
    }
  }
}

void AddTree(SceneBuilder* b, const Palette& p, const Eigen::Vector3f& base, RandomStream* rng) {
  const int id = b->NewObjectId();
  const float h = float(rng->Uniform(2.2, 4.0)), r = float(rng->Uniform(1.4, 2.6));
  Mesh* trunk = b->NewMesh("tree_trunk", p.bark, id);
  AddCylinder(trunk, base, float(rng->Uniform(0.12, 0.2)), h + r * 0.5f, 8);
  b->AddSphere(base + Eigen::Vector3f(0, 0, h + r * 0.8f), r, p.foliage, id);
  if (rng->Uniform() < 0.6)
    b->AddSphere(base + Eigen::Vector3f(float(rng->Uniform(-0.6, 0.6)), float(rng->Uniform(-0.6, 0.6)), h + r * 1.5f),
                 r * 0.7f, p.foliage, id);
}

void AddPole(SceneBuilder* b, const Palette& p, const Eigen::Vector3f& base, float height, bool sign,
             RandomStream* rng) {
  const int id = b->NewObjectId();
  Mesh* pole = b->NewMesh("pole", p.metal, id);
  AddCylinder(pole, base, 0.07f, height, 8);
  if (!sign) {
    // A street lamp arm towards the road (y = 0).
    const float dir = base.y() > 0 ? -1.0f : 1.0f;
    AddBox(pole, base + Eigen::Vector3f(0, dir * 0.9f, height - 0.05f), {0.05f, 0.9f, 0.05f});
    return;
  }
  const int colour = rng->Uniform() < 0.5 ? p.sign_red : p.sign_blue;
  const float s = float(rng->Uniform(0.5, 0.8));
  const Eigen::Vector3f c = base + Eigen::Vector3f(-0.1f, 0, height - 0.5f * s - 0.2f);
  Mesh* plate = b->NewMesh("sign", colour, id);
  AddBox(plate, c, {0.02f, s / 2, s / 2});
  Mesh* inner = b->NewMesh("sign_symbol", p.sign_white, id);
  AddBox(inner, c + Eigen::Vector3f(-0.025f, 0, 0), {0.005f, s * 0.3f, s * 0.1f});
}

void AddGround(SceneBuilder* b, int material, double x0, double x1, double y0, double y1, double z) {
  Mesh* g = b->NewMesh("ground", material);
  const float a = float(x0), e = float(x1), c = float(y0), d = float(y1), fz = float(z);
  AddQuad(g, {a, c, fz}, {e, c, fz}, {e, d, fz}, {a, d, fz}, {a, c}, {e, c}, {e, d}, {a, d});
}

Trajectory MakeEgoTrajectory(const SceneDescription& d, double lane_y, double end_x, uint64_t seed) {
  Trajectory trajectory;
  const double start = d.ego.start_x_m, v = d.ego.speed_mps;
  const double duration = v > 0 ? std::max(0.0, end_x - start) / v : 0.0;
  RandomStream rng(seed, 0, 0, "ego_weave");
  const double phase_y = rng.Uniform(0, 2 * M_PI), phase_yaw = rng.Uniform(0, 2 * M_PI);
  const double amp_y = d.ego.lateral_wobble_m, amp_yaw = d.ego.yaw_wobble_deg * M_PI / 180.0;
  const double dt = 0.05;
  const int n = std::max(2, static_cast<int>(std::ceil(duration / dt)) + 1);
  for (int i = 0; i < n; ++i) {
    const double t = duration > 0 ? std::min(duration, i * dt) : i * dt;
    const double x = start + v * t;
    const double y = lane_y + amp_y * std::sin(2 * M_PI * t / 7.0 + phase_y);
    const double yaw = amp_yaw * std::sin(2 * M_PI * t / 5.0 + phase_yaw);
    trajectory.times_s.push_back(i * dt);
    trajectory.world_from_lidar.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                                             Eigen::Vector3d(x, y, d.rig.lidar_height_m));
  }
  return trajectory;
}

void SetLight(const LightParams& light, Scene* scene) {
  const double az = light.sun_azimuth_deg * M_PI / 180.0, el = light.sun_elevation_deg * M_PI / 180.0;
  scene->sun.direction_to_sun =
      Eigen::Vector3f(float(std::cos(el) * std::cos(az)), float(std::cos(el) * std::sin(az)), float(std::sin(el)));
  scene->sun.irradiance = Eigen::Vector3f(1.0f, 0.97f, 0.9f) * float(light.sun_irradiance);
  scene->sun.ambient = Eigen::Vector3f(0.9f, 0.96f, 1.12f) * float(light.ambient);
}

}  // namespace calica::scenes_internal
