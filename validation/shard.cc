#include "validation/shard.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_io.h"

namespace calica {
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

namespace {

// A shard folder's JSON file, strictly parsed (duplicate keys, bad syntax:
// InputError naming it), kept in file order.
Json ReadOrderedJson(const fs::path& path) {
  const std::string bytes = ReadFileBytes(path.string(), "shard part");
  ParseJsonStrict(bytes, path.string());
  return Json::parse(bytes);
}

// The keys every shard must agree on (besides "shard" itself).
constexpr const char* kSameKeys[] = {"calica_version", "model", "predictor", "suite"};

struct Shard {
  fs::path dir;
  Json report, parts;
  int index = 0, count = 0;
};

Shard ReadShard(const std::string& dir_text) {
  Shard s;
  s.dir = dir_text;
  const fs::path report_path = s.dir / "report.json", parts_path = s.dir / "shard.json";
  s.report = ReadOrderedJson(report_path);
  if (!s.report.is_object() || !s.report.contains("scenarios") || !s.report["scenarios"].is_array())
    throw InputError(report_path.string(), "", "not a calica report (no \"scenarios\" list)");
  const auto shard = s.report.find("shard");
  if (shard == s.report.end() || !shard->is_object() || !shard->contains("index") || !shard->contains("count") ||
      !(*shard)["index"].is_number_integer() || !(*shard)["count"].is_number_integer() || !shard->contains("selected") ||
      !(*shard)["selected"].is_array())
    throw InputError(report_path.string(), "", "not a shard's report (no \"shard\": {index, count, selected}; run with --shard K/N)");
  s.index = (*shard)["index"].get<int>();
  s.count = (*shard)["count"].get<int>();
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    throw InputError(report_path.string(), "shard", "index " + std::to_string(s.index) + " of " + std::to_string(s.count) +
                                                       " is not 0 <= K < N");
  s.parts = ReadOrderedJson(parts_path);
  if (!s.parts.is_object() || !s.parts.contains("plots") || !s.parts["plots"].contains("scenarios") ||
      !s.parts["plots"]["scenarios"].is_array() || !s.parts.contains("images") || !s.parts["images"].is_array())
    throw InputError(parts_path.string(), "", "not a shard's parts (expected {shard, plots: {scenarios}, images})");
  if (s.parts["shard"] != *shard)
    throw InputError(parts_path.string(), "shard", "does not match report.json's (the folder mixes two runs)");
  if (s.parts["plots"]["scenarios"].size() != s.report["scenarios"].size())
    throw InputError(parts_path.string(), "plots", "one entry per scenario of report.json expected");
  return s;
}

std::string ScenarioName(const Json& scenario, const fs::path& report_path) {
  if (!scenario.is_object() || !scenario.contains("name") || !scenario["name"].is_string())
    throw InputError(report_path.string(), "scenarios", "a scenario without a name");
  return scenario["name"].get<std::string>();
}

// Frame-weighted means and sums of the shards' top-level timing.
Json MergedTiming(const std::vector<Shard>& shards) {
  double frames = 0, sim_frames = 0, total_s = 0, net_ms = 0, prep_ms = 0, sim_ms = 0;
  for (const Shard& s : shards) {
    const Json& t = s.report.value("timing", Json::object());
    const double n = t.value("frames", 0.0);
    double n_sim = 0;
    for (const Json& sc : s.report["scenarios"])
      if (sc.value("kind", std::string()) == "sim") n_sim += sc.value("frames", 0.0);
    frames += n;
    sim_frames += n_sim;
    total_s += t.value("total_s", 0.0);
    net_ms += t.value("net_ms_per_frame", 0.0) * n;
    prep_ms += t.value("prep_ms_per_frame", 0.0) * n;
    sim_ms += t.value("sim_ms_per_frame", 0.0) * n_sim;
  }
  return {{"sim_ms_per_frame", sim_ms / std::max(1.0, sim_frames)},
          {"net_ms_per_frame", net_ms / std::max(1.0, frames)},
          {"prep_ms_per_frame", prep_ms / std::max(1.0, frames)},
          {"frames", static_cast<int64_t>(frames)},
          {"total_s", total_s},
          {"shards", static_cast<int64_t>(shards.size())}};
}

}  // namespace

void WriteShardParts(const std::string& dir, const Json& report, const Json& plots, const std::vector<ReportImage>& images) {
  CALICA_CHECK(report.contains("shard"));
  const fs::path root(dir), image_dir = root / "images";
  std::error_code ec;
  fs::create_directories(image_dir, ec);
  if (ec) throw InputError(image_dir.string(), "", "cannot create the folder: " + ec.message());
  Json parts;
  parts["shard"] = report["shard"];
  parts["plots"] = plots;
  parts["images"] = Json::array();
  for (size_t i = 0; i < images.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%03zu.jpg", i);
    WriteFileAtomically((image_dir / name).string(),
                        std::string(images[i].jpeg.begin(), images[i].jpeg.end()));
    parts["images"].push_back({{"scenario", images[i].scenario}, {"caption", images[i].caption},
                               {"file", std::string("images/") + name}});
  }
  // Last: its presence means the images it names are written.
  WriteFileAtomically((root / "shard.json").string(), parts.dump(1) + "\n");
}

MergedRun MergeShards(const std::vector<std::string>& dirs) {
  if (dirs.empty()) throw ConfigError("--merge: no shard folders given");
  std::vector<Shard> shards;
  for (const std::string& d : dirs) shards.push_back(ReadShard(d));
  const Shard& first = shards.front();
  const fs::path first_report = first.dir / "report.json";
  if (first.count != static_cast<int>(shards.size()))
    throw InputError(first_report.string(), "shard.count", "the run has " + std::to_string(first.count) + " shards; --merge got " +
                                                             std::to_string(shards.size()) + " folders");
  std::map<int, const Shard*> by_index;
  for (const Shard& s : shards) {
    const std::string path = (s.dir / "report.json").string();
    for (const char* key : kSameKeys)
      if (s.report.value(key, Json()) != first.report.value(key, Json()))
        throw InputError(path, key, "differs from " + first_report.string() + "'s: the shards are not of one run");
    if (s.count != first.count)
      throw InputError(path, "shard.count", std::to_string(s.count) + ", but " + first_report.string() + " has " +
                                                std::to_string(first.count));
    if (s.report["shard"]["selected"] != first.report["shard"]["selected"])
      throw InputError(path, "shard.selected", "a different scenario selection than " + first_report.string() + "'s");
    if (!by_index.emplace(s.index, &s).second)
      throw InputError(path, "shard.index", "shard " + std::to_string(s.index) + " given twice (also " +
                                                (by_index[s.index]->dir / "report.json").string() + ")");
  }
  for (int k = 0; k < first.count; ++k)
    if (!by_index.count(k))
      throw InputError(first_report.string(), "shard", "shard " + std::to_string(k) + " of " + std::to_string(first.count) +
                                                         " is missing from --merge");

  // Each selected scenario from the shard that ran it.
  struct Entry {
    const Json* scenario = nullptr;
    const Json* plots = nullptr;
  };
  std::map<std::string, Entry> entries;
  for (const Shard& s : shards) {
    const fs::path path = s.dir / "report.json";
    for (size_t i = 0; i < s.report["scenarios"].size(); ++i) {
      const std::string name = ScenarioName(s.report["scenarios"][i], path);
      if (!entries.emplace(name, Entry{&s.report["scenarios"][i], &s.parts["plots"]["scenarios"][i]}).second)
        throw InputError(path.string(), "scenarios", "'" + name + "' was run by two shards");
    }
  }
  MergedRun out;
  Json& r = out.report;
  for (const auto& [key, value] : first.report.items()) {
    if (key == "shard") continue;
    if (key == "scenarios") {
      r["scenarios"] = Json::array();
      out.plots["scenarios"] = Json::array();
      for (const Json& name_json : first.report["shard"]["selected"]) {
        const std::string name = name_json.is_string() ? name_json.get<std::string>() : "";
        const auto e = entries.find(name);
        if (e == entries.end())
          throw InputError(first_report.string(), "shard.selected", "no shard ran the selected scenario '" + name + "'");
        Json scenario = *e->second.scenario;
        scenario.erase("pass");  // the merged gate judges again
        scenario.erase("failures");
        r["scenarios"].push_back(std::move(scenario));
        out.plots["scenarios"].push_back(*e->second.plots);
        entries.erase(e);
      }
      if (!entries.empty())
        throw InputError(first_report.string(), "shard.selected",
                         "a shard ran '" + entries.begin()->first + "', which the selection lacks");
    } else if (key == "gate") {
      r["gate"] = nullptr;
    } else if (key == "timing") {
      r["timing"] = MergedTiming(shards);
    } else {
      r[key] = value;
    }
  }
  for (const Shard& s : shards)
    for (const Json& image : s.parts["images"]) {
      const fs::path parts_path = s.dir / "shard.json";
      if (!image.is_object() || !image.value("file", Json()).is_string() || !image.value("scenario", Json()).is_string() ||
          !image.value("caption", Json()).is_string())
        throw InputError(parts_path.string(), "images", "an entry without scenario, caption and file");
      const std::string name = image["file"].get<std::string>();
      if (name.rfind("images/", 0) != 0 || name.find("..") != std::string::npos)
        throw InputError(parts_path.string(), "images", "'" + name + "' is not a file under the shard's images/");
      const fs::path file = s.dir / name;
      const std::string bytes = ReadFileBytes(file.string(), "overlay image");
      if (bytes.size() < 3 || static_cast<unsigned char>(bytes[0]) != 0xFF || static_cast<unsigned char>(bytes[1]) != 0xD8)
        throw InputError(file.string(), "", "not a JPEG file");
      out.images.push_back({image["scenario"].get<std::string>(), image["caption"].get<std::string>(),
                            std::vector<unsigned char>(bytes.begin(), bytes.end())});
    }
  // The unsharded run lists images scenario by scenario in suite order.
  std::map<std::string, size_t> rank;
  for (size_t i = 0; i < r["scenarios"].size(); ++i) rank[r["scenarios"][i]["name"].get<std::string>()] = i;
  std::stable_sort(out.images.begin(), out.images.end(), [&](const ReportImage& a, const ReportImage& b) {
    const size_t ra = rank.count(a.scenario) ? rank[a.scenario] : rank.size();
    const size_t rb = rank.count(b.scenario) ? rank[b.scenario] : rank.size();
    return ra < rb;
  });
  return out;
}

}  // namespace calica
