// Data-parallel training (calica/net/distributed.h) with the calica binary:
// two ranks on this machine train what one process trains with the same
// global batch and seed; a rank killed mid-run makes the other exit non-zero
// within its timeout, naming the lost rank; bad group options are exit 2.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calica/net/safetensors.h"
#include "tests/core/temp_dir.h"
#include "tests/free_port.h"
#include "tests/run_command.h"

namespace calica::net {
namespace {
namespace fs = std::filesystem;

std::string KittiObjectTraining() { return std::string(CALICA_KITTI_ROOT) + "/object/training"; }

// A 96x48 calica-s on the KITTI object training frames (all of them in
// training: the validation split hashes the frames' paths, which differ
// between checkouts), one thread per process, global batch 4, 15 steps an
// epoch, Adam at `lr` (5 warm-up steps, cosine decay).
std::string WriteConfig(const fs::path& dir, const std::string& name = "c", const std::string& lr = "1.0e-4",
                        int epochs = 5, const std::string& schedule = "cosine") {
  const std::string cfg = (dir / (name + ".yaml")).string();
  std::ofstream(cfg) << "model: {width: 0.25, input_width: 96, input_height: 48}\n"
                        "labels: {labels_per_frame: 20}\n"
                        "train: {sources: ['" << KittiObjectTraining() << "'], val_fraction: 0.0, val_labels: 0, "
                        "batch_size: 4, epochs: " << epochs << ", schedule: " << schedule << ", warmup_steps: 5, checkpoint_every: 1000, "
                        "threads: 1, seed: 12, lr: " << lr << "}\n";
  return cfg;
}

struct Proc {
  pid_t pid = -1;
  std::string log;
};

// Starts `calica ARGS...` with stdout and stderr into `log`.
Proc Start(const std::vector<std::string>& args, const std::string& log) {
  Proc p{fork(), log};
  if (p.pid == 0) {
    const std::string cmd = "exec " + std::string(CALICA_EXE) + [&] {
      std::string a;
      for (const std::string& s : args) a += " " + s;
      return a;
    }() + " >" + log + " 2>&1";
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return p;
}

int Wait(const Proc& p) {
  int status = 0;
  waitpid(p.pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> TrainArgs(const std::string& cfg, const fs::path& out, int steps) {
  return {"train", "--config", cfg, "--out", out.string(), "--max-steps", std::to_string(steps)};
}

std::vector<std::string> RankArgs(std::vector<std::string> args, int rank, int port, const std::string& timeout) {
  for (const std::string& a : {std::string("--world-size"), std::string("2"), std::string("--rank"), std::to_string(rank),
                               std::string("--master"), "127.0.0.1:" + std::to_string(port), std::string("--dist-timeout"),
                               timeout})
    args.push_back(a);
  return args;
}

// Reads a model's F32 tensors (by name).
std::map<std::string, std::vector<float>> Floats(const fs::path& path) {
  std::map<std::string, std::vector<float>> out;
  for (const auto& [name, t] : ReadSafeTensors(path.string()).tensors) {
    if (t.dtype != "F32") continue;
    std::vector<float>& v = out[name];
    v.resize(t.bytes.size() / 4);
    std::memcpy(v.data(), t.bytes.data(), v.size() * 4);
  }
  return out;
}

// The same weights within float tolerance, through the binary:
// ||w_2 - w_1|| / ||w_1 - w_0|| over every trained tensor (w_0 the seeded
// init, w_1 one process, w_2 two ranks; BatchNorm running statistics aside)
// below 0.1, the bound of distributed_test.cc's FiftySteps test, which
// derives it from the rounding yardstick (one process with its batches
// reordered ends up to 2e-2 away) and its negative controls (0.4, 0.6).
// Measured: 1.3e-3 with this config (lr 3e-5); over twelve other seeds and
// configs at lr 1e-5 to 1e-4, 4e-6 to 4.9e-2; with per-rank BatchNorm
// statistics 0.46, without the gradient all-reduce 0.59 (lr 1e-4).
TEST(DistributedTrain, TwoRanksTrainWhatOneProcessTrains) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_ddp_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteConfig(dir, "c", "3.0e-5");
  const int steps = 50;
  const Proc zero = Start(TrainArgs(WriteConfig(dir, "zero", "1.0e-12"), dir / "zero.safetensors", 1),
                          (dir / "zero.log").string());
  ASSERT_EQ(Wait(zero), 0) << Slurp(zero.log);
  const Proc one = Start(TrainArgs(cfg, dir / "one.safetensors", steps), (dir / "one.log").string());
  ASSERT_EQ(Wait(one), 0) << Slurp(one.log);
  const int port = testing_util::FreePort();
  const Proc r0 = Start(RankArgs(TrainArgs(cfg, dir / "two.safetensors", steps), 0, port, "120"), (dir / "r0.log").string());
  const Proc r1 = Start(RankArgs(TrainArgs(cfg, dir / "two.safetensors", steps), 1, port, "120"), (dir / "r1.log").string());
  ASSERT_EQ(Wait(r0), 0) << Slurp(r0.log);
  ASSERT_EQ(Wait(r1), 0) << Slurp(r1.log);
  EXPECT_EQ(Slurp(r1.log), "") << "rank 1 prints nothing";
  EXPECT_NE(Slurp(r0.log).find("done, 50 steps"), std::string::npos) << Slurp(r0.log);

  const auto w0 = Floats(dir / "zero.safetensors"), w1 = Floats(dir / "one.safetensors"), w2 = Floats(dir / "two.safetensors");
  ASSERT_EQ(w1.size(), w2.size());
  double apart = 0, moved = 0;
  for (const auto& [name, a] : w1) {
    if (name.find("running_") != std::string::npos) continue;
    const std::vector<float>& b = w2.at(name);
    const std::vector<float>& z = w0.at(name);
    ASSERT_EQ(a.size(), b.size()) << name;
    for (size_t i = 0; i < a.size(); ++i) {
      apart += (static_cast<double>(a[i]) - b[i]) * (static_cast<double>(a[i]) - b[i]);
      moved += (static_cast<double>(a[i]) - z[i]) * (static_cast<double>(a[i]) - z[i]);
    }
  }
  const double ratio = std::sqrt(apart / moved);
  std::printf("two ranks vs one process after %d steps: |w2 - w1| / |w1 - w0| = %.2e (|w1 - w0| = %.3f)\n", steps, ratio,
              std::sqrt(moved));
  EXPECT_GT(std::sqrt(moved), 1e-2);  // trained weights, not two copies of the init
  EXPECT_LT(ratio, 0.1);
}

// Two ranks resumed: 10 steps, then --resume to 20, give the bytes of 20
// steps straight (every rank loads rank 0's checkpoint from the shared run
// folder; the data order depends only on (seed, step); a constant learning
// rate, since --max-steps sets the cosine schedule's length).
TEST(DistributedTrain, GroupResumeContinuesExactly) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_ddp_resume_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteConfig(dir, "c", "1.0e-4", 5, "constant");
  const auto group = [&](const fs::path& out, int steps, bool resume) {
    const int port = testing_util::FreePort();
    std::vector<std::string> args = TrainArgs(cfg, out, steps);
    if (resume) args.push_back("--resume");
    const Proc r0 = Start(RankArgs(args, 0, port, "120"), (dir / "r0.log").string());
    const Proc r1 = Start(RankArgs(args, 1, port, "120"), (dir / "r1.log").string());
    EXPECT_EQ(Wait(r0), 0) << Slurp(r0.log);
    EXPECT_EQ(Wait(r1), 0) << Slurp(r1.log);
    return Slurp(r0.log);
  };
  group(dir / "straight.safetensors", 20, false);
  group(dir / "resumed.safetensors", 10, false);
  EXPECT_NE(group(dir / "resumed.safetensors", 20, true).find("resumed from"), std::string::npos);
  EXPECT_TRUE(Slurp((dir / "straight.safetensors").string()) == Slurp((dir / "resumed.safetensors").string()))
      << "the resumed group's weights differ from the straight run's";
}

// A rank killed (SIGKILL) in the middle of training: the survivor's next
// collective fails, it names the lost rank and exits 2 within the timeout
// (plus its 10 s roll call), leaving the checkpoint it had.
TEST(DistributedTrain, KilledRankStopsTheOtherWithANamedPeer) {
  if (!fs::exists(KittiObjectTraining())) GTEST_SKIP() << "no KITTI samples at " << KittiObjectTraining();
  const testing_util::TempDir tmp("calica_ddp_kill_test_");
  const fs::path dir = tmp.path();
  const std::string cfg = WriteConfig(dir, "c", "1.0e-4", 10000);
  const int port = testing_util::FreePort();
  const auto args = TrainArgs(cfg, dir / "m.safetensors", 100000);
  const Proc r0 = Start(RankArgs(args, 0, port, "20"), (dir / "r0.log").string());
  const Proc r1 = Start(RankArgs(args, 1, port, "20"), (dir / "r1.log").string());
  // Once the group trains (rank 0 announced it), kill rank 1.
  for (int i = 0; i < 600 && Slurp(r0.log).find("rank 0 of 2") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  kill(r1.pid, SIGKILL);
  const auto t0 = std::chrono::steady_clock::now();
  Wait(r1);
  const int code = Wait(r0);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string log = Slurp(r0.log);
  EXPECT_EQ(code, 2) << log;
  EXPECT_LT(s, 20 + 10 + 5) << log;
  EXPECT_NE(log.find("rank 0 of 2: lost rank 1"), std::string::npos) << log;
  const size_t error = log.find("calica: error");
  std::printf("survivor exited %d after %.1f s: %s", code, s, error == std::string::npos ? "" : log.substr(error).c_str());
}

// Bad group options, and a group that does not form: exit 2, one line.
TEST(DistributedTrain, BadGroupOptionsAreExitTwo) {
  const testing_util::TempDir tmp("calica_ddp_bad_test_");
  const std::string cfg = WriteConfig(tmp.path());
  const std::string base = std::string(CALICA_EXE) + " train --config " + cfg + " --out " + (tmp.path() / "m.safetensors").string();
  for (const std::string& extra : std::vector<std::string>{" --world-size 2 --rank 2", " --world-size 2 --rank 0 --master nohost",
                                   " --world-size 2 --rank 0 --master h:99999", " --world-size 8 --rank 1",
                                   " --world-size 2 --rank 1 --master 127.0.0.1:1 --dist-timeout 0",
                                   // no rank 0 to meet: the group does not form within the timeout
                                   " --world-size 2 --rank 1 --master 127.0.0.1:" + std::to_string(testing_util::FreePort()) +
                                       " --dist-timeout 3"}) {
    const auto [code, out] = testing_util::RunCommand(base + extra);
    EXPECT_EQ(code, 2) << extra << "\n" << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << extra << "\n" << out;
  }
}

}  // namespace
}  // namespace calica::net
