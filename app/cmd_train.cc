// calica train --config FILE.yaml --out MODEL.safetensors [--resume] [--run-dir DIR] [--max-steps N] [--init MODEL [--init-grow]] [--recalibrate-bn N] [--fit-sigma N]
//              [--world-size N --rank R --master HOST:PORT [--dist-timeout S]]
#include "app/command.h"

#ifdef CALICA_HAVE_NET
#include "calica/net/train.h"
#endif

namespace calica::app {

#ifdef CALICA_HAVE_NET
void RegisterTrain(CLI::App& app, Runner& runner) {
  auto opts = std::make_shared<TrainOptions>();
  CLI::App* sub = app.add_subcommand("train", "Train CaLiCaNet (data sources in the config)");
  sub->add_option("--config", opts->config_path, "Model/training config (YAML), e.g. assets/models/calica-s.yaml")->required();
  sub->add_option("--out", opts->out_path, "Output weights (.safetensors), rewritten at each epoch end")->required();
  sub->add_option("--run-dir", opts->run_dir, "Checkpoints and metrics.csv (default: OUT.run)");
  sub->add_flag("--resume", opts->resume, "Continue from RUN_DIR/checkpoint.pt");
  sub->add_option("--init", opts->init_path, "Start from these weights (same architecture; fine-tuning)");
  sub->add_flag("--init-grow", opts->init_grow,
                "With --init: the config may add modules the file lacks (e.g. model.corr_fine); they start at the file's function");
  sub->add_option("--recalibrate-bn", opts->recalibrate_bn,
                  "No training: re-estimate the --init model's BatchNorm statistics over N training batches and write it");
  sub->add_option("--fit-sigma", opts->fit_sigma,
                  "No training: calibrate the --init model's predicted sigmas on N validation labels (2-sigma coverage 95 %) "
                  "and write it");
  sub->add_option("--max-steps", opts->max_steps, "Stop after this many steps (overrides train.max_steps)");
  sub->add_option("--world-size", opts->world_size,
                  "Data-parallel: the number of ranks (default $WORLD_SIZE, else $SLURM_NTASKS, else 1)");
  sub->add_option("--rank", opts->rank, "Data-parallel: this process's rank (default $RANK, else $SLURM_PROCID, else 0)");
  sub->add_option("--master", opts->master,
                  "Data-parallel: HOST:PORT of rank 0's rendezvous store (default $MASTER_ADDR:$MASTER_PORT, else 127.0.0.1:29500)");
  sub->add_option("--dist-timeout", opts->dist_timeout_s,
                  "Data-parallel: seconds to wait for the group to form and for each collective (default 300)");
  sub->callback([&runner, opts] { runner = [opts] { return RunTrain(*opts); }; });
}
#else
void RegisterTrain(CLI::App& app, Runner& runner) {
  RegisterUnavailable(app, runner, "train", "Train CaLiCaNet", "calica train --config FILE.yaml --out MODEL.safetensors",
                      "built with CALICA_BUILD_NET=OFF");
}
#endif

}  // namespace calica::app
