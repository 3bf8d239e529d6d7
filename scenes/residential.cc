// `residential`: a quiet street of one- and two-storey houses with gable
// roofs set behind front yards, fences and hedges along the lots, driveways,
// trees and a few parked cars.
#include <cmath>

#include "scenes/generators.h"
#include "scenes/street_kit.h"

namespace calica::scenes_internal {

namespace {

const Eigen::Vector3f kWallColours[] = {{0.75f, 0.72f, 0.62f}, {0.62f, 0.5f, 0.38f}, {0.55f, 0.6f, 0.62f},
                                        {0.72f, 0.62f, 0.48f}, {0.5f, 0.25f, 0.18f}};
const Eigen::Vector3f kRoofColours[] = {{0.35f, 0.12f, 0.08f}, {0.18f, 0.18f, 0.2f}, {0.4f, 0.25f, 0.15f}};

}  // namespace

Scene GenerateResidential(const SceneDescription& d, uint64_t seed) {
  SceneBuilder b("residential");
  const Palette p = AddPalette(&b, d, seed);
  const ResidentialParams& r = d.residential;
  const double x0 = SceneBeginX(d), x1 = SceneEndX(d);
  const double parking = 2.2;
  const double paved = AddStreet(&b, p, d.road, x0, x1, parking);
  AddGround(&b, p.grass, x0 - 50, x1 + 50, -paved - 150, paved + 150);

  RandomStream rng(seed, 0, 0, "residential_lots");
  int index = 0;
  for (int side : {-1, 1}) {
    for (double lot = x0; lot + r.lot_width_m <= x1; lot += r.lot_width_m, ++index) {
      const double w = rng.Uniform(r.house_width_min_m, r.house_width_max_m);
      const double hx = lot + rng.Uniform(1.0, std::max(1.0, r.lot_width_m - w - 1.0));
      const int storeys = 1 + static_cast<int>(rng.NextU64() % static_cast<uint64_t>(r.storeys_max));
      const double floor_h = 2.8;
      const double wall_h = storeys * floor_h + 0.3;
      const double y_front = paved + r.front_yard_m, y_back = y_front + r.house_depth_m;
      Material wall;
      wall.name = "house_wall_" + std::to_string(index);
      wall.texture = TextureKind::kFacade;
      wall.albedo = kWallColours[rng.NextU64() % 5];
      wall.albedo2 = {0.08f, 0.1f, 0.12f};
      wall.albedo3 = {0.85f, 0.85f, 0.82f};
      wall.scale = float(floor_h);
      wall.wall_texture = rng.Uniform() < 0.4 ? TextureKind::kBrick : TextureKind::kFlat;
      wall.wall_scale = 0.075f;
      wall.lidar_reflectivity = 0.35f;
      wall.seed = HashKey(seed, 0, static_cast<uint64_t>(index), HashPurpose("house_wall"));
      const int wall_mat = b.AddMaterial(wall);
      Material roof;
      roof.name = "roof_" + std::to_string(index % 3);
      roof.texture = TextureKind::kBrick;
      roof.albedo = kRoofColours[index % 3];
      roof.albedo2 = roof.albedo * 0.5f;
      roof.scale = 0.3f;
      roof.lidar_reflectivity = 0.2f;
      roof.seed = HashKey(seed, 0, static_cast<uint64_t>(index % 3), HashPurpose("roof"));
      const int roof_mat = b.AddMaterial(roof);
      const int id = b.NewObjectId();
      Mesh* house = b.NewMesh("house", wall_mat, id);
      const float ylo = float(side > 0 ? y_front : -y_back), yhi = float(side > 0 ? y_back : -y_front);
      AddBox(house, Eigen::AlignedBox3f(Eigen::Vector3f(float(hx), ylo, 0.0f), Eigen::Vector3f(float(hx + w), yhi, float(wall_h))),
             false);
      Mesh* roof_mesh = b.NewMesh("roof", roof_mat, id);
      // Ridge parallel to the street, slight overhang.
      AddGableRoof(roof_mesh, {float(hx + w / 2), float((ylo + yhi) / 2), float(wall_h)}, float(w / 2 + 0.4),
                   float((yhi - ylo) / 2 + 0.4), float(rng.Uniform(2.0, 3.5)));
      // Driveway from the sidewalk to the house side.
      if (r.driveway_width_m > 0) {
        const double dx = hx + w + 0.3;
        if (dx + r.driveway_width_m < lot + r.lot_width_m) {
          Mesh* drive = b.NewMesh("driveway", p.sidewalk);
          const float a = float(dx), e = float(dx + r.driveway_width_m);
          const float y_a = float(side * paved), y_b = float(side * y_back);
          const float lo = std::min(y_a, y_b), hi = std::max(y_a, y_b);
          AddQuad(drive, {a, lo, 0.01f}, {e, lo, 0.01f}, {e, hi, 0.01f}, {a, hi, 0.01f}, {a, lo}, {e, lo}, {e, hi}, {a, hi});
          if (rng.Uniform() < 0.5)
            AddCar(&b, p, {float(dx + r.driveway_width_m / 2), float(side * (y_front + 2.5)), 0.01f},
                   float(M_PI / 2), &rng);
        }
      }
      // Fence or hedge along the front of the lot (gap at the driveway).
      const float yf = float(side * (paved + 0.4));
      const double u = rng.Uniform();
      if (u < r.fence_probability) {
        Mesh* fence = b.NewMesh("fence", p.bark);
        for (double x = lot; x < lot + r.lot_width_m - r.driveway_width_m - 0.5; x += 1.2)
          AddBox(fence, Eigen::AlignedBox3f(Eigen::Vector3f(float(x), yf - 0.05f, 0), Eigen::Vector3f(float(x) + 0.1f, yf + 0.05f, 1.0f)),
                 false);
        AddBox(fence, Eigen::AlignedBox3f(Eigen::Vector3f(float(lot), yf - 0.03f, 0.75f),
                                          Eigen::Vector3f(float(lot + r.lot_width_m - r.driveway_width_m - 0.5), yf + 0.03f, 0.85f)));
      } else if (u < r.fence_probability + r.hedge_probability) {
        Mesh* hedge = b.NewMesh("hedge", p.foliage);
        AddBox(hedge, Eigen::AlignedBox3f(Eigen::Vector3f(float(lot), yf - 0.4f, 0),
                                          Eigen::Vector3f(float(lot + r.lot_width_m - r.driveway_width_m - 0.5), yf + 0.4f, 1.2f)),
               false);
      }
      // Trees in the front yard.
      double trees = r.trees_per_lot;
      while (trees > 0) {
        if (trees >= 1 || rng.Uniform() < trees)
          AddTree(&b, p, {float(lot + rng.Uniform(1, r.lot_width_m - 1)), float(side * (paved + rng.Uniform(1.5, r.front_yard_m - 1.0))), 0.0f},
                  &rng);
        trees -= 1;
      }
    }
  }
  // Parked cars on the street.
  RandomStream car_rng(seed, 0, 0, "residential_cars");
  if (r.parked_cars_per_100m > 0) {
    const double spacing = 100.0 / r.parked_cars_per_100m;
    const double y = CarriagewayHalfWidth(d.road) + parking / 2;
    for (int side : {-1, 1})
      for (double x = x0 + car_rng.Uniform(0, spacing); x < x1; x += spacing * car_rng.Uniform(0.6, 1.4))
        AddCar(&b, p, {float(x), float(side * y), 0.0f}, float(car_rng.Uniform(-0.05, 0.05)), &car_rng);
  }
  Scene scene = b.Finish();
  SetLight(d.light, &scene);
  scene.trajectory = MakeEgoTrajectory(d, ForwardLaneCenterY(d.road, d.ego.lane), d.ego.start_x_m + d.road.length_m, seed);
  return scene;
}

}  // namespace calica::scenes_internal
