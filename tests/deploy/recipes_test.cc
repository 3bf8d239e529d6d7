// The deploy/ recipes, run here with N local processes: the Slurm scripts
// under bash with the variables Slurm sets (SLURM_ARRAY_TASK_ID/COUNT; for
// srun a stand-in that starts SLURM_NTASKS copies with SLURM_PROCID), the
// Kubernetes manifests parsed (yaml-cpp) and each index's container command
// run with the manifest's env and JOB_COMPLETION_INDEX, the paths pointed at a
// temporary folder and the sizes made small. What they produce must equal one
// unsharded run: the sim union byte for byte, the merged validate report
// apart from timings; the data-parallel recipes must train to the end.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>


#include "tests/core/temp_dir.h"
#include "tests/free_port.h"
#include "tests/run_command.h"

namespace calica {
namespace {
namespace fs = std::filesystem;
using Env = std::map<std::string, std::string>;

const std::string kDeploy = std::string(CALICA_SOURCE_DIR) + "/deploy";

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string EnvPrefix(const Env& env) {
  std::string p = "env";
  for (const auto& [k, v] : env) p += " " + k + "=" + Quote(v);
  return p;
}

// Runs the commands at once (one process each) and waits for all; returns
// their exit codes and output.
std::vector<std::pair<int, std::string>> RunAll(const std::vector<std::string>& commands, const fs::path& dir) {
  std::vector<pid_t> pids;
  for (size_t i = 0; i < commands.size(); ++i) {
    const std::string log = (dir / ("cmd" + std::to_string(i) + ".log")).string();
    const pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", (commands[i] + " >" + log + " 2>&1").c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    pids.push_back(pid);
  }
  std::vector<std::pair<int, std::string>> out;
  for (size_t i = 0; i < pids.size(); ++i) {
    int status = 0;
    waitpid(pids[i], &status, 0);
    std::ifstream in(dir / ("cmd" + std::to_string(i) + ".log"));
    std::stringstream s;
    s << in.rdbuf();
    out.emplace_back(WIFEXITED(status) ? WEXITSTATUS(status) : -1, s.str());
  }
  return out;
}

// The manifest's Job (the document of kind Job), its container command
// line (command + args, a /bin/sh -c script) and env, with `overrides`.
struct JobSpec {
  int completions = 1;
  std::string script;
  Env env;
};
JobSpec ReadJob(const std::string& path, const Env& overrides) {
  JobSpec job;
  bool found = false;
  for (const YAML::Node& doc : YAML::LoadAllFromFile(path)) {
    if (doc["kind"].as<std::string>() != "Job") continue;
    found = true;
    job.completions = doc["spec"]["completions"].as<int>();
    const YAML::Node c = doc["spec"]["template"]["spec"]["containers"][0];
    const auto command = c["command"].as<std::vector<std::string>>();
    EXPECT_EQ(command, (std::vector<std::string>{"/bin/sh", "-c"})) << path;
    job.script = c["args"][0].as<std::string>();
    for (const YAML::Node& e : c["env"]) job.env[e["name"].as<std::string>()] = e["value"].as<std::string>();
    if (doc["spec"]["completionMode"]) {
      EXPECT_EQ(doc["spec"]["completionMode"].as<std::string>(), "Indexed") << path;
      EXPECT_EQ(doc["spec"]["parallelism"].as<int>(), job.completions) << path;
    }
  }
  EXPECT_TRUE(found) << path;
  for (const auto& [k, v] : overrides) {
    EXPECT_TRUE(job.env.count(k) || k == "MASTER_ADDR" || k == "MASTER_PORT") << path << " has no env " << k;
    job.env[k] = v;
  }
  return job;
}

// Each index's command of an Indexed Job (`completions` of them).
std::vector<std::string> JobCommands(const JobSpec& job) {
  std::vector<std::string> out;
  for (int k = 0; k < job.completions; ++k) {
    Env env = job.env;
    env["JOB_COMPLETION_INDEX"] = std::to_string(k);
    out.push_back(EnvPrefix(env) + " /bin/sh -c " + Quote(job.script));
  }
  return out;
}

// Slurm array tasks 0..n-1 of a script.
std::vector<std::string> ArrayCommands(const std::string& script, int n, const Env& env) {
  std::vector<std::string> out;
  for (int k = 0; k < n; ++k) {
    Env e = env;
    e["SLURM_ARRAY_TASK_ID"] = std::to_string(k);
    e["SLURM_ARRAY_TASK_COUNT"] = std::to_string(n);
    out.push_back(EnvPrefix(e) + " bash " + Quote(script));
  }
  return out;
}

// Every file under `root` (relative path -> bytes).
std::map<std::string, std::string> Tree(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    out[fs::relative(e.path(), root).string()] = s.str();
  }
  return out;
}

nlohmann::json WithoutTimings(const fs::path& report) {
  std::ifstream in(report);
  nlohmann::json j = nlohmann::json::parse(in);
  j.erase("timing");
  for (auto& s : j["scenarios"]) s.erase("timing");
  return j;
}

const std::string kExe = CALICA_EXE;

TEST(Recipes, ShellScriptsParse) {
  for (const auto& e : fs::directory_iterator(kDeploy + "/slurm")) {
    const auto [code, out] = testing_util::RunCommand("bash -n " + Quote(e.path().string()));
    EXPECT_EQ(code, 0) << e.path() << "\n" << out;
  }
  for (const auto& e : fs::directory_iterator(kDeploy + "/k8s")) EXPECT_NO_THROW(YAML::LoadAllFromFile(e.path().string())) << e.path();
}

// Sharded sim, both recipes with 3 shards: the union is the unsharded sequence.
TEST(Recipes, ShardedSimIsTheWholeSequence) {
  const testing_util::TempDir tmp("calica_recipes_sim_");
  const fs::path dir = tmp.path();
  const Env sizes = {{"CALICA", kExe}, {"SCENE", "residential"}, {"FRAMES", "5"}, {"SEED", "3"}, {"DRIFT", "thermal"}};
  const auto [code, out] = testing_util::RunCommand(kExe + " sim --scene residential --frames 5 --seed 3 --drift thermal --quiet --out " +
                                                    (dir / "whole").string());
  ASSERT_EQ(code, 0) << out;
  const auto whole = Tree(dir / "whole");

  Env slurm = sizes;
  slurm["OUT"] = (dir / "slurm").string();
  for (const auto& [c, o] : RunAll(ArrayCommands(kDeploy + "/slurm/sim-array.sbatch", 3, slurm), dir)) ASSERT_EQ(c, 0) << o;
  EXPECT_TRUE(Tree(dir / "slurm") == whole) << "Slurm array union differs from one run";

  Env k8s = sizes;
  k8s["OUT"] = (dir / "k8s").string();
  k8s["SHARDS"] = "3";
  JobSpec job = ReadJob(kDeploy + "/k8s/sim-indexed-job.yaml", k8s);
  job.completions = 3;
  for (const auto& [c, o] : RunAll(JobCommands(job), dir)) ASSERT_EQ(c, 0) << o;
  EXPECT_TRUE(Tree(dir / "k8s") == whole) << "Indexed Job union differs from one run";
}

// Sharded validate + merge, both recipes with 2 shards of a 3-scenario suite:
// the merged report is the unsharded one apart from timings.
TEST(Recipes, ShardedValidateMergesToTheWholeReport) {
  const testing_util::TempDir tmp("calica_recipes_validate_");
  const fs::path dir = tmp.path();
  const std::string suite = (dir / "suite.yaml").string();
  std::ofstream(suite) << "name: recipes\nseed: 5\ndefaults: {camera_scale: 0.25, lidar: vlp16}\nscenarios:\n"
                          "  - {name: a, scene: city, frames: 4, drift: none}\n"
                          "  - {name: b, scene: residential, frames: 4, drift: random-walk}\n"
                          "  - {name: c, scene: highway, frames: 3, drift: none}\n";
  const std::string model = std::string(CALICA_ASSETS_DIR) + "/models/calica-s.safetensors";
  const auto [code, out] = testing_util::RunCommand(kExe + " validate --suite " + suite + " --model " + model +
                                                    " --threads 2 --out " + (dir / "whole").string());
  ASSERT_TRUE(code == 0 || code == 1) << out;
  const nlohmann::json whole = WithoutTimings(dir / "whole" / "report.json");

  const Env common = {{"CALICA", kExe}, {"SUITE", suite}, {"MODEL", model}};
  Env slurm = common;
  slurm["OUT"] = (dir / "slurm").string();
  for (const auto& [c, o] : RunAll(ArrayCommands(kDeploy + "/slurm/validate-array.sbatch", 2, slurm), dir)) ASSERT_EQ(c, 0) << o;
  const auto merged = RunAll({EnvPrefix({{"CALICA", kExe}, {"OUT", slurm["OUT"]}}) + " bash " +
                              Quote(kDeploy + "/slurm/validate-merge.sbatch")},
                             dir);
  EXPECT_EQ(merged[0].first, code) << merged[0].second;
  EXPECT_EQ(WithoutTimings(dir / "slurm" / "merged" / "report.json").dump(), whole.dump());

  Env k8s = common;
  k8s["OUT"] = (dir / "k8s").string();
  k8s["SHARDS"] = "2";
  JobSpec job = ReadJob(kDeploy + "/k8s/validate-indexed-job.yaml", k8s);
  job.completions = 2;
  for (const auto& [c, o] : RunAll(JobCommands(job), dir)) ASSERT_EQ(c, 0) << o;
  const JobSpec merge = ReadJob(kDeploy + "/k8s/validate-merge-job.yaml", {{"CALICA", kExe}, {"OUT", k8s["OUT"]}});
  const auto km = RunAll(JobCommands(merge), dir);
  EXPECT_EQ(km[0].first, code) << km[0].second;
  EXPECT_EQ(WithoutTimings(dir / "k8s" / "merged" / "report.json").dump(), whole.dump());
}

// Data-parallel training, both recipes with 2 ranks on this machine, a few
// steps of a small config: the group forms, trains and rank 0 writes the model.
TEST(Recipes, DataParallelTrainingRuns) {
  const std::string kitti = std::string(CALICA_KITTI_ROOT) + "/object/training";
  if (!fs::exists(kitti)) GTEST_SKIP() << "no KITTI samples at " << kitti;
  const testing_util::TempDir tmp("calica_recipes_train_");
  const fs::path dir = tmp.path();
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "model: {width: 0.25, input_width: 96, input_height: 48}\n"
                        "labels: {labels_per_frame: 4}\n"
                        "train: {sources: ['" << kitti << "'], val_fraction: 0.2, val_labels: 4, batch_size: 4, "
                        "epochs: 10, threads: 1}\n";
  // srun's stand-in: SLURM_NTASKS copies of the command, SLURM_PROCID each.
  const std::string srun = (dir / "srun").string();
  std::ofstream(srun) << "#!/bin/sh\npids=\nfor i in $(seq 0 $((SLURM_NTASKS - 1))); do SLURM_PROCID=$i \"$@\" & pids=\"$pids $!\"; done\n"
                         "code=0\nfor p in $pids; do wait $p || code=$?; done\nexit $code\n";
  fs::permissions(srun, fs::perms::owner_all);
  const Env slurm = {{"CALICA", kExe},
                     {"CONFIG", cfg},
                     {"OUT", (dir / "slurm.safetensors").string()},
                     {"TRAIN_ARGS", "--max-steps 3 --dist-timeout 60"},
                     {"SRUN", srun},
                     {"SLURM_NTASKS", "2"},
                     {"SLURM_JOB_NODELIST", "localhost"},
                     {"MASTER_ADDR", "127.0.0.1"},
                     {"MASTER_PORT", std::to_string(testing_util::FreePort())}};
  const auto rs = RunAll({EnvPrefix(slurm) + " bash " + Quote(kDeploy + "/slurm/train-ddp.sbatch")}, dir);
  ASSERT_EQ(rs[0].first, 0) << rs[0].second;
  EXPECT_NE(rs[0].second.find("rank 0 of 2"), std::string::npos) << rs[0].second;
  EXPECT_NE(rs[0].second.find("done, 3 steps"), std::string::npos) << rs[0].second;
  EXPECT_TRUE(fs::exists(dir / "slurm.safetensors"));

  const JobSpec job = ReadJob(kDeploy + "/k8s/train-indexed-job.yaml",
                              {{"CALICA", kExe},
                               {"CONFIG", cfg},
                               {"OUT", (dir / "k8s.safetensors").string()},
                               {"TRAIN_ARGS", "--max-steps 3 --dist-timeout 60"},
                               {"MASTER_ADDR", "127.0.0.1"},
                               {"MASTER_PORT", std::to_string(testing_util::FreePort())}});
  EXPECT_EQ(job.completions, std::stoi(job.env.at("WORLD_SIZE")));
  const auto rk = RunAll(JobCommands(job), dir);
  for (const auto& [c, o] : rk) ASSERT_EQ(c, 0) << o;
  EXPECT_NE(rk[0].second.find("done, 3 steps"), std::string::npos) << rk[0].second;
  // Both recipes train the same model (same config, seed and world size).
  EXPECT_EQ(Tree(dir).at("k8s.safetensors"), Tree(dir).at("slurm.safetensors"));
}

}  // namespace
}  // namespace calica
