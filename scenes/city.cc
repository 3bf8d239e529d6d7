// `city`: a street canyon. Buildings of several floors with windowed
// facades, doors and shop fronts line both sides behind sidewalks with curbs;
// parked cars in parking strips, trees, lamp posts and signs on the
// sidewalks. Rich in edges at every distance.
#include <cmath>

#include "scenes/generators.h"
#include "scenes/street_kit.h"

namespace calica::scenes_internal {

namespace {

// Facade colours (linear RGB): sandstone, red brick, grey, cream, ochre, blue-grey.
const Eigen::Vector3f kFacadeColours[] = {{0.55f, 0.45f, 0.32f}, {0.45f, 0.2f, 0.14f}, {0.42f, 0.42f, 0.42f},
                                          {0.7f, 0.65f, 0.52f},  {0.6f, 0.42f, 0.18f}, {0.32f, 0.38f, 0.45f}};

Material FacadeMaterial(const CityParams& c, int index, RandomStream* rng, uint64_t seed) {
  Material m;
  m.name = "facade_" + std::to_string(index);
  m.texture = TextureKind::kFacade;
  m.albedo = kFacadeColours[rng->NextU64() % 6] * float(rng->Uniform(0.85, 1.1));
  m.albedo2 = Eigen::Vector3f(0.08f, 0.1f, 0.13f);
  m.albedo3 = rng->Uniform() < 0.5 ? Eigen::Vector3f(0.82f, 0.8f, 0.75f) : Eigen::Vector3f(0.2f, 0.2f, 0.2f);
  m.scale = float(c.floor_height_m * rng->Uniform(0.95, 1.08));
  std::string wall = c.facade_texture;
  if (wall == "mixed") {
    const char* kinds[] = {"brick", "concrete", "plaster"};
    wall = kinds[rng->NextU64() % 3];
  }
  m.wall_texture = wall == "brick" ? TextureKind::kBrick : wall == "concrete" ? TextureKind::kConcrete : TextureKind::kFlat;
  m.wall_scale = wall == "brick" ? 0.075f : 0.6f;
  m.lidar_reflectivity = float(rng->Uniform(0.2, 0.45));
  m.seed = HashKey(seed, 0, static_cast<uint64_t>(index), HashPurpose("facade"));
  return m;
}

}  // namespace

Scene GenerateCity(const SceneDescription& d, uint64_t seed) {
  SceneBuilder b("city");
  const Palette p = AddPalette(&b, d, seed);
  const CityParams& c = d.city;
  const double x0 = SceneBeginX(d), x1 = SceneEndX(d);
  const double parking = 2.3;  // parking strip each side of the carriageway
  const double paved = AddStreet(&b, p, d.road, x0, x1, parking);
  AddGround(&b, p.gravel, x0 - 50, x1 + 50, -paved - 200, paved + 200);

  RandomStream rng(seed, 0, 0, "city_buildings");
  int facade_index = 0;
  for (int side : {-1, 1}) {
    double x = x0;
    while (x < x1) {
      if (rng.Uniform() < c.gap_probability) x += rng.Uniform(3.0, 9.0);  // an alley
      const double w = rng.Uniform(c.building_width_min_m, c.building_width_max_m);
      const double h = rng.Uniform(c.building_height_min_m, c.building_height_max_m);
      const double setback = rng.Uniform() < 0.2 ? rng.Uniform(0.5, 2.0) : 0.0;
      const double y_in = paved + setback, y_out = paved + setback + c.building_depth_m;
      const int mat = b.AddMaterial(FacadeMaterial(c, facade_index++, &rng, seed));
      Mesh* building = b.NewMesh("building", mat);
      const Eigen::Vector3f lo(float(x), float(side > 0 ? y_in : -y_out), 0.0f);
      const Eigen::Vector3f hi(float(x + w), float(side > 0 ? y_out : -y_in), float(h));
      AddBox(building, Eigen::AlignedBox3f(lo, hi), false);
      // Some roofs carry a smaller block (stair house, machinery).
      if (rng.Uniform() < 0.3) {
        const float cx = float(x + w * rng.Uniform(0.3, 0.7)), cy = float(side * (y_in + y_out) / 2);
        AddBox(building, {cx, cy, float(h + 1.2)}, {float(w * 0.15), float(c.building_depth_m * 0.2), 1.2f}, 0.0f,
               false);
      }
      x += w;
    }
  }

  // Parked cars in the parking strips.
  RandomStream car_rng(seed, 0, 0, "city_cars");
  const double car_y = CarriagewayHalfWidth(d.road) + parking / 2;
  const double spacing = c.parked_cars_per_100m > 0 ? 100.0 / c.parked_cars_per_100m : 0.0;
  if (spacing > 0) {
    for (int side : {-1, 1}) {
      for (double x = x0 + car_rng.Uniform(0, spacing); x < x1; x += spacing * car_rng.Uniform(0.6, 1.4)) {
        const float yaw = float(car_rng.Uniform(-0.04, 0.04));
        AddCar(&b, p, {float(x), float(side * car_y), 0.0f}, yaw, &car_rng);
      }
    }
  }
  // Trees and poles on the sidewalks.
  const double furniture_y = paved - d.road.sidewalk_width_m + 0.7;
  RandomStream tree_rng(seed, 0, 0, "city_trees");
  if (c.tree_spacing_m > 0) {
    for (int side : {-1, 1}) {
      for (double x = x0 + tree_rng.Uniform(0, c.tree_spacing_m); x < x1;
           x += c.tree_spacing_m * tree_rng.Uniform(0.7, 1.3)) {
        AddTree(&b, p, {float(x), float(side * furniture_y), float(d.road.curb_height_m)}, &tree_rng);
      }
    }
  }
  RandomStream pole_rng(seed, 0, 0, "city_poles");
  if (c.pole_spacing_m > 0) {
    for (int side : {-1, 1}) {
      for (double x = x0 + pole_rng.Uniform(0, c.pole_spacing_m); x < x1;
           x += c.pole_spacing_m * pole_rng.Uniform(0.8, 1.2)) {
        const bool sign = pole_rng.Uniform() < c.sign_probability;
        AddPole(&b, p, {float(x), float(side * (furniture_y - 0.3)), float(d.road.curb_height_m)},
                sign ? float(pole_rng.Uniform(2.6, 3.2)) : float(pole_rng.Uniform(5.5, 7.5)), sign, &pole_rng);
      }
    }
  }

  Scene scene = b.Finish();
  SetLight(d.light, &scene);
  scene.trajectory = MakeEgoTrajectory(d, ForwardLaneCenterY(d.road, d.ego.lane), d.ego.start_x_m + d.road.length_m, seed);
  return scene;
}

}  // namespace calica::scenes_internal
