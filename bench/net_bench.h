// `calica bench net`: CaLiCaNet throughput on this machine.
#pragma once

#include <string>

namespace calica {

struct NetBenchOptions {
  std::string config_path;  // model config; empty: the shipped assets/models/calica-s.yaml
  std::string model_path;   // optional weights (else random init; timing is the same)
  int threads = 2;
  int infer_iterations = 30;
  int train_steps = 6;
  int label_samples = 64;
};

struct NetBenchResult {
  int width = 0, height = 0, batch = 0, threads = 0;
  double infer_ms_per_frame = 0;      // batch 1, forward only
  double train_samples_per_s = 0;     // forward + backward + Adam, config batch
  double label_samples_per_s = 0;     // label generation (one thread)
  std::string Report() const;         // a few lines for the terminal
};

NetBenchResult RunNetBench(const NetBenchOptions& options);

}  // namespace calica
