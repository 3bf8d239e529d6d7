// `calica train`: trains CaLiCaNet from a YAML config (calica/net/config.h).
//
// Run folder (default MODEL + ".run"): checkpoint.pt (model, Adam state,
// step; written every train.checkpoint_every steps, at each epoch end and on
// SIGINT), metrics.csv (one row per epoch), train.log lines. --resume
// continues from checkpoint.pt at the same step with the same data order:
// label k of step s depends only on (seed, s, k), so a resumed run sees the
// batches the uninterrupted run would have seen.
//
// Data-parallel (calica/net/distributed.h): --world-size N ranks, each started
// with its --rank (or WORLD_SIZE / RANK / MASTER_ADDR / MASTER_PORT as
// torchrun sets them, or Slurm's SLURM_NTASKS / SLURM_PROCID), train the
// model one process trains with the same config: the same global batch
// (train.batch_size), split across the ranks, gradients summed, BatchNorm
// synchronised. The run folder must be shared (rank 0 writes it, every rank
// reads the checkpoint on --resume). Two differences from one process: the
// global batch must hold at least one label per rank, and an epoch's last,
// partial batch is skipped when it has fewer labels than ranks.
#pragma once

#include <string>

namespace calica {

struct TrainOptions {
  std::string config_path;
  std::string out_path;   // MODEL.safetensors (written atomically at each epoch end and at the end)
  std::string run_dir;    // empty: out_path + ".run"
  bool resume = false;
  int max_steps = 0;      // > 0 overrides train.max_steps
  // A .safetensors model of the same architecture whose weights start a new
  // run (fine-tuning; fresh Adam state and schedule). Ignored by a run that
  // resumes from its checkpoint.
  std::string init_path;
  // With init_path: the config may add modules the file lacks (e.g.
  // model.corr_fine); they start so that the net computes the file's
  // function (LoadTensorsInto's grow, weights.h).
  bool init_grow = false;
  // > 0: no training. The BatchNorm statistics of the --init model are
  // re-estimated as plain averages over this many training batches (labels
  // as the first steps of a run draw them, in train mode, no weight update)
  // and the model is written to out_path. Makes a model's eval-mode
  // normalisation the one it was trained with ("precise BN"); with
  // model.modality_bn it turns a model trained before the switch into one
  // with per-modality statistics.
  int recalibrate_bn = 0;
  // > 0: no training. The predicted sigmas of the --init model are calibrated
  // on this many validation labels (drawn as validation draws them, both
  // protocols as labels.loop_fraction says): per group (scale, xi, rotation
  // per axis with sigma_rot / sqrt(3), translation per axis) the factor is
  // half the 95th percentile of |error| / sigma, so that 95 % of the errors
  // fall within 2 sigma. Prints the coverage before and after per domain
  // (synthetic, KITTI) and writes the model with uncertainty.sigma_scale set
  // in its config. Needs validation frames (train.val_fraction > 0).
  int fit_sigma = 0;
  // Data-parallel group; unset values come from the environment (above):
  // world_size 0, rank -1, master "" (HOST:PORT).
  int world_size = 0;
  int rank = -1;
  std::string master;
  double dist_timeout_s = 300;  // rendezvous and each collective
  std::string Check() const;
};

// Returns the exit code: 0 done, 130 interrupted (checkpoint and model
// written). Throws ConfigError / InputError for bad configs and data.
int RunTrain(const TrainOptions& options);

}  // namespace calica
