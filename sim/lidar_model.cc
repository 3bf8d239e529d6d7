#include "sim/lidar_model.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/units.h"
#include "core/yaml_fields.h"

namespace calica {

namespace {

using yaml_fields::Reader;

// A laser row's location: "line N" (yaml_fields::LineNumber), "" when unknown.
std::string LineOf(const YAML::Node& node) {
  const int line = yaml_fields::LineNumber(node);
  return line > 0 ? "line " + std::to_string(line) : "";
}

// The table's keys but `lasers`; ranges are LidarModel::Check()'s.
template <typename V>
void VisitTable(V& v, LidarModel& m) {
  v.Field("name", m.name);
  v.Field("columns_per_revolution", m.columns_per_revolution);
  v.Field("blocks", m.num_blocks);
  v.Field("rotation_hz", m.rotation_hz);
  v.Field("min_range_m", m.min_range_m);
  v.Field("max_range_m", m.max_range_m);
  v.Field("range_noise_sigma_m", m.range_noise_sigma_m);
  v.Section("detection", [&] {
    v.Field("min_energy", m.min_energy);
    v.Field("attenuation_per_m", m.attenuation_per_m);
    v.Field("retro_gain", m.retro_gain);
    v.Field("random_dropout", m.random_dropout);
  });
}

}  // namespace

std::string LidarModel::Check() const {
  if (lasers.empty()) return "lasers: at least one laser is required";
  if (columns_per_revolution <= 0) return "columns_per_revolution must be > 0";
  if (num_blocks <= 0) return "blocks must be > 0";
  if (!(rotation_hz > 0) || !std::isfinite(rotation_hz)) return "rotation_hz must be > 0";
  if (!(min_range_m >= 0) || !(max_range_m > min_range_m) || !std::isfinite(max_range_m))
    return "ranges must satisfy 0 <= min_range_m < max_range_m < inf";
  if (!(range_noise_sigma_m >= 0) || !std::isfinite(range_noise_sigma_m)) return "range_noise_sigma_m must be >= 0";
  if (!(min_energy >= 0) || !std::isfinite(min_energy)) return "detection.min_energy must be >= 0";
  if (!(attenuation_per_m >= 0) || !std::isfinite(attenuation_per_m)) return "detection.attenuation_per_m must be >= 0";
  if (!(retro_gain >= 1) || !std::isfinite(retro_gain)) return "detection.retro_gain must be >= 1";
  if (!(random_dropout >= 0 && random_dropout < 1)) return "detection.random_dropout must be in [0, 1)";
  for (size_t i = 0; i < lasers.size(); ++i) {
    const LidarLaser& l = lasers[i];
    if (!std::isfinite(l.elevation_rad) || std::abs(l.elevation_rad) >= kPi / 2)
      return "lasers[" + std::to_string(i) + "]: elevation must be in (-90, 90) deg";
    if (!std::isfinite(l.azimuth_offset_rad)) return "lasers[" + std::to_string(i) + "]: azimuth offset not finite";
    if (l.block < 0 || l.block >= num_blocks)
      return "lasers[" + std::to_string(i) + "]: block must be in [0, blocks)";
  }
  for (const auto& b : BlockLasers())
    if (b.empty()) return "every block needs at least one laser";
  return "";
}

std::vector<std::vector<int>> LidarModel::BlockLasers() const {
  std::vector<std::vector<int>> blocks(static_cast<size_t>(std::max(num_blocks, 0)));
  for (size_t i = 0; i < lasers.size(); ++i)
    if (lasers[i].block >= 0 && lasers[i].block < num_blocks) blocks[lasers[i].block].push_back(static_cast<int>(i));
  return blocks;
}

long LidarModel::NumRaysPerSweep() const {
  const auto blocks = BlockLasers();
  long n = 0;
  for (int c = 0; c < columns_per_revolution; ++c) n += static_cast<long>(blocks[c % num_blocks].size());
  return n;
}

LidarModel LoadLidarModel(const std::string& path) {
  const YAML::Node root = yaml_fields::LoadYamlMap(ReadFileBytes(path, "Lidar table"), path, "the keys of a Lidar table");
  Reader reader(root, path);
  for (const char* key : {"name", "columns_per_revolution", "rotation_hz", "max_range_m", "lasers"}) reader.Require(key);
  LidarModel m;
  VisitTable(reader, m);
  const YAML::Node lasers = reader.Raw("lasers");
  if (!lasers.IsSequence()) throw InputError(path, LineOf(lasers), "'lasers' must be a list");
  for (const YAML::Node& row : lasers) {
    // [elevation_deg, azimuth_offset_deg, block]
    if (!row.IsSequence() || row.size() != 3)
      throw InputError(path, LineOf(row), "a laser row is [elevation_deg, azimuth_offset_deg, block]");
    LidarLaser laser;
    try {
      laser.elevation_rad = row[0].as<double>() * kRadPerDeg;
      laser.azimuth_offset_rad = row[1].as<double>() * kRadPerDeg;
      laser.block = row[2].as<int>();
    } catch (const YAML::Exception&) {
      throw InputError(path, LineOf(row), "a laser row is [elevation_deg, azimuth_offset_deg, block] (numbers)");
    }
    m.lasers.push_back(laser);
  }
  reader.CheckNoUnknownKeys();
  const std::string problem = m.Check();
  if (!problem.empty()) throw InputError(path, "", problem);
  return m;
}

std::string LidarAssetsDir() {
  if (const char* env = std::getenv("CALICA_ASSETS_DIR"); env && *env) return std::string(env) + "/lidars";
  return std::string(CALICA_DEFAULT_ASSETS_DIR) + "/lidars";
}

LidarModel LidarModelByName(const std::string& name_or_path) {
  const bool is_path = name_or_path.size() > 5 && name_or_path.substr(name_or_path.size() - 5) == ".yaml";
  return LoadLidarModel(is_path ? name_or_path : LidarAssetsDir() + "/" + name_or_path + ".yaml");
}

}  // namespace calica
