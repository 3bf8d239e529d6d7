#include "calica/net/train.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <yaml-cpp/yaml.h>

#include "calica/net/augment.h"
#include "calica/net/data.h"
#include "calica/net/distributed.h"
#include "calica/net/weights.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/random.h"
#include "core/shard.h"

namespace calica {
namespace fs = std::filesystem;
using namespace calica::net;

namespace {

std::atomic<bool> g_interrupted{false};
void OnSigint(int) { g_interrupted = true; }

struct Batch {
  torch::Tensor rgb, depth;
  std::vector<Correction> labels;
  std::vector<Calibration> believed, truth;
};

// Gain and offset drawn from the label key (so --resume repeats them), applied
// inside the valid area only (outside stays 0, the "no image" value).
void JitterPhotometric(Sample* s, double jitter, uint64_t key) {
  RandomStream rs(key, 0, 0, "photometric");
  const double gain = std::exp(rs.Uniform(-std::log1p(jitter), std::log1p(jitter)));
  const double offset = rs.Uniform(-jitter, jitter);
  s->rgb = (s->rgb * gain + offset) * s->valid;
}

Batch MakeBatch(const std::vector<BaseFrame>& frames, const std::vector<std::pair<int, uint64_t>>& items,
                const NetConfig& config, bool augment) {
  Batch b;
  std::vector<torch::Tensor> rgb, depth;
  for (const auto& [fi, key] : items) {
    // The label's base frame, mirrored for a share of the labels
    // (labels.mirror_probability, training only), and its believed lens
    // (labels.believed_jitter).
    const bool mirror = augment && config.labels.mirror_probability > 0 &&
                        RandomStream(key, 0, 0, "mirror").Uniform() < config.labels.mirror_probability;
    const BaseFrame base = WithBelievedLens(mirror ? MirrorBaseFrame(frames[fi]) : frames[fi],
                                            DrawBelievedLens(config, frames[fi].theta0, key));
    const Correction c = DrawDeviation(config, base.theta0, key);
    const Eigen::Quaterniond turn = DrawRigRotation(config, key);
    Sample s = DrawLoopLabel(config, key) ? MakeLoopSample(base, c, config, turn) : MakeSample(base, c, config, turn);
    if (augment) s.rgb = ApplyCameraRealism(s.rgb, s.valid, config.train.camera_realism, key);
    if (augment && config.train.photometric_jitter > 0) JitterPhotometric(&s, config.train.photometric_jitter, key);
    rgb.push_back(s.rgb);
    depth.push_back(s.depth);
    b.labels.push_back(s.label);
    b.believed.push_back(s.believed);
    b.truth.push_back(s.truth);
  }
  b.rgb = torch::stack(rgb);
  b.depth = torch::stack(depth);
  return b;
}

double LearningRate(const NetTrainConfig& t, int64_t step, int64_t total) {
  if (step < t.warmup_steps) return t.lr * (step + 1) / static_cast<double>(t.warmup_steps + 1);
  const double p = total > t.warmup_steps ? static_cast<double>(step - t.warmup_steps) / (total - t.warmup_steps) : 1.0;
  if (t.schedule == "cosine") return t.lr * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(M_PI * std::min(1.0, p))));
  if (t.schedule == "step") return t.lr * (p < 0.5 ? 1.0 : p < 0.75 ? 0.3 : 0.1);
  return t.lr;
}

// Validation means: the loss and its terms (ComputeLoss, label-range units;
// the paper's ablation compares these "terminal losses") and the physical
// errors (ComputeErrors).
struct ValMetrics {
  double loss = 0, lf = 0, lxi = 0, lq = 0, lt = 0, rot_deg = 0, trans_m = 0, f_px = 0, xi = 0;
  int n = 0;
};

// With a group, each rank scores its part of every validation batch and the
// sums are all-reduced (eval mode: no collective inside the forward pass).
ValMetrics Validate(CalicaNet& model, const std::vector<BaseFrame>& val, const NetConfig& c, ProcessGroup* group = nullptr) {
  ValMetrics m;
  if (val.empty() || c.train.val_labels == 0) return m;
  double* const sums_of[] = {&m.loss, &m.lf, &m.lxi, &m.lq, &m.lt, &m.rot_deg, &m.trans_m, &m.f_px, &m.xi};
  const int kSums = static_cast<int>(std::size(sums_of));
  torch::NoGradGuard ng;
  model->eval();
  const int rank = group ? group->rank() : 0, world = group ? group->size() : 1;
  for (int begin = 0; begin < c.train.val_labels; begin += c.train.batch_size) {
    const int end = std::min(c.train.val_labels, begin + c.train.batch_size);
    int mine_begin = 0, mine_end = 0;
    ShardRange(end - begin, rank, world, &mine_begin, &mine_end);
    if (mine_begin == mine_end) continue;
    std::vector<std::pair<int, uint64_t>> items;
    for (int i = begin + mine_begin; i < begin + mine_end; ++i)
      items.emplace_back(i % static_cast<int>(val.size()), HashKey(c.train.seed, i, 0, HashPurpose("val")));
    Batch b = MakeBatch(val, items, c, /*augment=*/false);
    Outputs o = model->forward(b.rgb, b.depth);
    const LossTerms l = ComputeLoss(o, TargetsFromLabels(b.labels, b.believed, c), c);
    const double n = static_cast<double>(items.size());
    m.loss += l.total.item<double>() * n;
    m.lf += l.lf.item<double>() * n;
    m.lxi += l.lxi.item<double>() * n;
    m.lq += l.lq.item<double>() * n;
    m.lt += l.lt.item<double>() * n;
    for (size_t i = 0; i < items.size(); ++i) {
      const CalibrationErrors e =
          ComputeErrors(ApplyCorrection(b.believed[i], CorrectionFromOutputs(o, static_cast<int64_t>(i), b.believed[i], c)), b.truth[i]);
      m.rot_deg += e.rot_axis_mean_deg;
      m.trans_m += e.trans_axis_mean_m;
      m.f_px += e.f_err_px;
      m.xi += e.xi_err;
    }
    m.n += static_cast<int>(items.size());
  }
  model->train();
  if (group) {
    torch::Tensor sums = torch::zeros({kSums + 1}, torch::kDouble);
    for (int i = 0; i < kSums; ++i) sums[i] = *sums_of[i];
    sums[kSums] = static_cast<double>(m.n);
    group->AllReduceSum(sums, "the validation all-reduce");
    for (int i = 0; i < kSums; ++i) *sums_of[i] = sums[i].item<double>();
    m.n = static_cast<int>(sums[kSums].item<double>());
  }
  for (double* v : sums_of) *v /= std::max(1, m.n);
  return m;
}

// See TrainOptions::recalibrate_bn.
void RecalibrateBatchNorm(CalicaNet& model, const std::vector<BaseFrame>& frames, const NetConfig& config, int batches) {
  // Each BatchNorm with the momentum it is restored to afterwards.
  std::vector<std::pair<torch::nn::BatchNorm2dImpl*, c10::optional<double>>> bns;
  for (const auto& m : model->modules(/*include_self=*/false))
    if (auto* bn = m->as<torch::nn::BatchNorm2dImpl>()) bns.emplace_back(bn, bn->options.momentum());
  for (auto& [bn, momentum] : bns) {
    bn->reset_running_stats();
    bn->options.momentum(c10::nullopt);  // cumulative average over the batches
  }
  torch::NoGradGuard ng;
  model->train();
  LabelSchedule schedule(config, frames);
  for (int s = 0; s < batches; ++s) {
    Batch b = MakeBatch(frames, schedule.Items(s), config, /*augment=*/true);
    model->forward(b.rgb, b.depth);
  }
  for (auto& [bn, momentum] : bns) bn->options.momentum(momentum);
  model->eval();
}

// See TrainOptions::fit_sigma. Ratios |error| / sigma of the head's own
// sigmas (factors 1), per group and domain (0 synthetic, 1 KITTI).
struct SigmaRatios {
  std::vector<double> r[2][4];
  int labels[2] = {0, 0};
};

SigmaRatios CollectSigmaRatios(CalicaNet& model, const std::vector<BaseFrame>& val, const NetConfig& c, int n_labels) {
  SigmaRatios out;
  const auto& r = c.labels.ranges;
  const double rot_range_rad = r.rot_deg * M_PI / 180.0;
  torch::NoGradGuard ng;
  model->eval();
  for (int begin = 0; begin < n_labels; begin += c.train.batch_size) {
    const int end = std::min(n_labels, begin + c.train.batch_size);
    std::vector<std::pair<int, uint64_t>> items;
    for (int i = begin; i < end; ++i)
      items.emplace_back(i % static_cast<int>(val.size()), HashKey(c.train.seed, i, 0, HashPurpose("sigma-fit")));
    Batch b = MakeBatch(val, items, c, /*augment=*/false);
    Outputs o = model->forward(b.rgb, b.depth);
    const Targets t = TargetsFromLabels(b.labels, b.believed, c);
    const torch::Tensor sig = torch::exp(0.5 * o.log_var).to(torch::kDouble);
    for (size_t i = 0; i < items.size(); ++i) {
      const int64_t k = static_cast<int64_t>(i);
      const int domain = val[items[i].first].real ? 1 : 0;
      ++out.labels[domain];
      out.r[domain][0].push_back(std::abs(o.f_n[k].item<double>() - t.f_n[k].item<double>()) / sig[k][0].item<double>());
      out.r[domain][1].push_back(std::abs(o.xi_n[k].item<double>() - t.xi_n[k].item<double>()) / sig[k][1].item<double>());
      // Physical errors of the extrinsics (camera frame), per axis.
      const Calibration p = ApplyCorrection(b.believed[i], CorrectionFromOutputs(o, k, b.believed[i], c));
      const Eigen::Vector3d dr = RotationVectorFromQuaternion(p.cam_from_lidar.rotation * b.truth[i].cam_from_lidar.rotation.conjugate());
      const Eigen::Vector3d dt = p.cam_from_lidar.translation - b.truth[i].cam_from_lidar.translation;
      const double s_rot_axis = sig[k][2].item<double>() * rot_range_rad / std::sqrt(3.0);
      const double s_trans = sig[k][3].item<double>() * r.trans_m;
      for (int a = 0; a < 3; ++a) {
        out.r[domain][2].push_back(std::abs(dr[a]) / s_rot_axis);
        out.r[domain][3].push_back(std::abs(dt[a]) / s_trans);
      }
    }
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  return i + 1 < v.size() ? v[i] + (pos - i) * (v[i + 1] - v[i]) : v.back();
}

double Coverage(const std::vector<double>& ratios, double factor) {
  if (ratios.empty()) return std::nan("");
  return static_cast<double>(std::count_if(ratios.begin(), ratios.end(), [&](double x) { return x <= 2.0 * factor; }))
         / ratios.size();
}

// The config text with uncertainty.sigma_scale set (the rest re-emitted as
// YAML; comments are not kept).
std::string WithSigmaScale(const std::string& yaml, const NetUncertaintyConfig& u) {
  YAML::Node root = yaml.empty() ? YAML::Node(YAML::NodeType::Map) : YAML::Load(yaml);
  YAML::Node s = root["uncertainty"]["sigma_scale"];
  s["scale"] = u.scale;
  s["xi"] = u.xi;
  s["rot"] = u.rot;
  s["trans"] = u.trans;
  YAML::Emitter e;
  e.SetDoublePrecision(6);
  e << root;
  return std::string(e.c_str()) + "\n";
}

// A run killed after its last checkpoint may have written metrics.csv rows
// for later steps (the last one perhaps cut short); the resumed run writes
// them again. Keeps the header and the complete rows (as many columns as the
// header) of steps <= `step` (column 2), rewritten atomically.
void DropMetricsAfter(const std::string& csv, int64_t step) {
  std::ifstream in(csv);
  std::string header;
  if (!in || !std::getline(in, header)) return;
  const auto columns = std::count(header.begin(), header.end(), ',');
  std::string kept = header + "\n", line;
  while (std::getline(in, line)) {
    if (std::count(line.begin(), line.end(), ',') != columns) continue;
    const auto a = line.find(',');
    if (std::atoll(line.c_str() + a + 1) <= step) kept += line + "\n";
  }
  WriteFileAtomically(csv, kept);
}

void SaveCheckpoint(const std::string& path, CalicaNet& model, torch::optim::Adam& opt, int64_t step,
                    const std::string& yaml) {
  torch::serialize::OutputArchive a;
  torch::serialize::OutputArchive ma, oa;
  model->save(ma);
  opt.save(oa);
  a.write("model", ma);
  a.write("optimizer", oa);
  a.write("step", torch::tensor(step, torch::kLong));
  a.write("config_yaml", c10::IValue(yaml));
  const std::string tmp = path + ".tmp";
  a.save_to(tmp);
  fs::rename(tmp, path);
}

int64_t LoadCheckpoint(const std::string& path, CalicaNet& model, torch::optim::Adam& opt, const std::string& yaml) {
  torch::serialize::InputArchive a;
  try {
    a.load_from(path);
  } catch (const c10::Error& e) {
    throw InputError(path, "", "not a readable checkpoint");
  }
  c10::IValue stored;
  a.read("config_yaml", stored);
  if (!stored.isString() || stored.toStringRef() != yaml)
    throw ConfigError(path + ": the checkpoint was written with a different config; resume with the same file");
  torch::serialize::InputArchive ma, oa;
  a.read("model", ma);
  a.read("optimizer", oa);
  model->load(ma);
  opt.load(oa);
  torch::Tensor step;
  a.read("step", step);
  return step.item<int64_t>();
}

// Every rank starts from rank 0's parameters and buffers (as DDP does).
void BroadcastState(CalicaNet& model, ProcessGroup& group) {
  torch::NoGradGuard ng;
  for (torch::Tensor t : model->parameters()) group.Broadcast(t, "the initial broadcast of the weights");
  for (torch::Tensor t : model->buffers()) group.Broadcast(t, "the initial broadcast of the BatchNorm statistics");
}

// HOST:PORT of --master; ConfigError otherwise.
void ParseMaster(const std::string& text, std::string* host, int* port) {
  const size_t colon = text.rfind(':');
  char* end = nullptr;
  const long p = colon == std::string::npos ? 0 : std::strtol(text.c_str() + colon + 1, &end, 10);
  if (colon == std::string::npos || colon == 0 || end == text.c_str() + colon + 1 || *end != '\0' || p < 1 || p > 65535)
    throw ConfigError("--master: expected HOST:PORT with a port in [1, 65535], got '" + text + "'");
  *host = text.substr(0, colon);
  *port = static_cast<int>(p);
}

}  // namespace

std::string TrainOptions::Check() const {
  if (config_path.empty()) return "--config: required";
  if (out_path.empty()) return "--out: required";
  if (max_steps < 0) return "--max-steps: must be >= 0";
  if (recalibrate_bn < 0) return "--recalibrate-bn: must be >= 0";
  if (recalibrate_bn > 0 && init_path.empty()) return "--recalibrate-bn: needs --init MODEL";
  if (init_grow && init_path.empty()) return "--init-grow: needs --init MODEL";
  if (fit_sigma < 0) return "--fit-sigma: must be >= 0";
  if (fit_sigma > 0 && init_path.empty()) return "--fit-sigma: needs --init MODEL";
  if (fit_sigma > 0 && recalibrate_bn > 0) return "--fit-sigma: not with --recalibrate-bn (run one, then the other)";
  if (init_grow && fit_sigma > 0) return "--init-grow: not with --fit-sigma (new modules have no trained weights)";
  if (init_grow && recalibrate_bn > 0) return "--init-grow: not with --recalibrate-bn (new modules have no trained weights)";
  if (world_size < 0) return "--world-size: must be >= 1";
  if (!(dist_timeout_s > 0) || !std::isfinite(dist_timeout_s)) return "--dist-timeout: must be > 0 seconds";
  return "";
}

int RunTrain(const TrainOptions& options) {
  if (std::string e = options.Check(); !e.empty()) throw ConfigError(e);
  // Line-buffered stdout: a run's lines reach a log file (Slurm, Kubernetes,
  // nohup) as they are printed.
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  NetConfig config = LoadNetConfig(options.config_path);
  if (options.max_steps > 0) config.train.max_steps = options.max_steps;
  std::string master_host;
  int master_port = 0;
  if (!options.master.empty()) ParseMaster(options.master, &master_host, &master_port);
  const DistributedOptions dist =
      ResolveDistributed(options.world_size, options.rank, master_host, master_port, options.dist_timeout_s);
  if (std::string e = dist.Check(); !e.empty()) throw ConfigError(e);
  if (dist.enabled() && options.recalibrate_bn > 0) throw ConfigError("--recalibrate-bn: runs in one process (--world-size 1)");
  if (dist.enabled() && options.fit_sigma > 0) throw ConfigError("--fit-sigma: runs in one process (--world-size 1)");
  if (dist.enabled() && config.train.batch_size < dist.world_size)
    throw ConfigError(options.config_path + ": train.batch_size " + std::to_string(config.train.batch_size) +
                      " is smaller than the world size " + std::to_string(dist.world_size) + " (each rank needs a label)");
  // Rank 0 writes and reports; the others train quietly.
  const bool lead = dist.rank == 0;
  if (config.train.sources.empty()) throw ConfigError(options.config_path + ": train.sources: no data sources");
  const std::string run_dir = options.run_dir.empty() ? options.out_path + ".run" : options.run_dir;
  if (lead) fs::create_directories(run_dir);
  const std::string ckpt = (fs::path(run_dir) / "checkpoint.pt").string();
  const std::string csv = (fs::path(run_dir) / "metrics.csv").string();
  torch::set_num_threads(config.train.threads);
  torch::manual_seed(config.train.seed);

  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  const std::string base_dir = fs::absolute(options.config_path).parent_path().string();
  TrainData data = BuildTrainData(config, base_dir, lead);
  if (lead) std::printf("calica train: %s (%.1f s)\n", data.report.Brief().c_str(), elapsed());
  if (data.train.empty()) throw InputError(options.config_path, "train.sources", "no training frames left after the gates");
  LabelSchedule schedule(config, data.train, dist.world_size);
  if (schedule.labels_per_epoch() < dist.world_size)
    throw ConfigError(options.config_path + ": an epoch has fewer labels (frames x labels.labels_per_frame x weight) than the " +
                      std::to_string(dist.world_size) + " ranks");

  CalicaNet model(config);
  if (options.fit_sigma > 0) {
    if (data.val.empty())
      throw ConfigError(options.config_path + ": --fit-sigma: no validation frames (train.val_fraction > 0 and two groups needed)");
    const SafeTensorsFile init = ReadSafeTensors(options.init_path);
    LoadTensorsInto(model, init, options.init_path, /*depth_bn_from_shared=*/true);
    const SigmaRatios ratios = CollectSigmaRatios(model, data.val, config, options.fit_sigma);
    NetUncertaintyConfig u;
    double* const factor[4] = {&u.scale, &u.xi, &u.rot, &u.trans};
    const char* const names[4] = {"scale", "xi", "rot", "trans"};
    for (int g = 0; g < 4; ++g) {
      std::vector<double> pooled = ratios.r[0][g];
      pooled.insert(pooled.end(), ratios.r[1][g].begin(), ratios.r[1][g].end());
      *factor[g] = std::clamp(0.5 * Quantile(pooled, 0.95), 1e-3, 1000.0);
    }
    for (int d = 0; d < 2; ++d) {
      if (ratios.labels[d] == 0) continue;
      std::printf("calica train: %s validation, %d labels: 2-sigma coverage", d ? "KITTI" : "synthetic", ratios.labels[d]);
      for (int g = 0; g < 4; ++g)
        std::printf("%s %s %.3f -> %.3f", g ? "," : "", names[g], Coverage(ratios.r[d][g], 1.0),
                    Coverage(ratios.r[d][g], *factor[g]));
      std::printf("\n");
    }
    const NetConfig fitted = ParseNetConfig(WithSigmaScale(config.yaml, u), options.config_path + " (with the fitted sigma_scale)");
    CalicaNet out_model(fitted);
    LoadTensorsInto(out_model, init, options.init_path, /*depth_bn_from_shared=*/true);
    out_model->eval();
    SaveModel(options.out_path, out_model);
    std::printf("calica train: sigma_scale scale %.3f, xi %.3f, rot %.3f, trans %.3f (%.0f s); model %s\n", u.scale, u.xi,
                u.rot, u.trans, elapsed(), options.out_path.c_str());
    return 0;
  }
  if (options.recalibrate_bn > 0) {
    LoadTensorsInto(model, ReadSafeTensors(options.init_path), options.init_path, /*depth_bn_from_shared=*/true);
    const ValMetrics before = Validate(model, data.val, config);
    RecalibrateBatchNorm(model, data.train, config, options.recalibrate_bn);
    const ValMetrics after = Validate(model, data.val, config);
    model->eval();
    SaveModel(options.out_path, model);
    std::printf(
                 "calica train: BatchNorm statistics re-estimated over %d batches (%.0f s); validation rot %.3f -> %.3f deg, "
                 "trans %.4f -> %.4f m, f %.2f -> %.2f px, xi %.4f -> %.4f; model %s\n",
                 options.recalibrate_bn, elapsed(), before.rot_deg, after.rot_deg, before.trans_m, after.trans_m, before.f_px,
                 after.f_px, before.xi, after.xi, options.out_path.c_str());
    return 0;
  }
  std::vector<torch::Tensor> params;
  for (auto& p : model->parameters())
    if (p.requires_grad()) params.push_back(p);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(config.train.lr).weight_decay(config.train.weight_decay));
  // The group forms once the data are loaded (the slow part of the start),
  // so the rendezvous timeout does not have to cover it.
  std::unique_ptr<ProcessGroup> group;
  if (dist.enabled()) {
    group = std::make_unique<ProcessGroup>(dist);
    model->SynchroniseBatchNorm(group.get());
    if (lead) std::printf("calica train: rank 0 of %d (master %s:%d)\n", dist.world_size, dist.master_addr.c_str(), dist.master_port);
  }
  if (lead) {
    int64_t loop_share = static_cast<int64_t>(std::lround(100 * config.labels.loop_fraction));
    std::printf("calica train: %lld labels per epoch from %zu frames (%lld %% in the loop's protocol)\n",
                static_cast<long long>(schedule.labels_per_epoch()), data.train.size(), static_cast<long long>(loop_share));
  }
  int64_t total = schedule.steps_per_epoch() * config.train.epochs;
  if (config.train.max_steps > 0) total = std::min<int64_t>(total, config.train.max_steps);
  int64_t step = 0;
  const bool resumed = options.resume && fs::exists(ckpt);
  if (resumed) {
    step = LoadCheckpoint(ckpt, model, opt, config.yaml);
    if (lead) DropMetricsAfter(csv, step);
    if (lead) std::printf("calica train: resumed from %s at step %lld\n", ckpt.c_str(), static_cast<long long>(step));
  } else {
    if (!options.init_path.empty()) {
      const std::vector<std::string> grown = LoadTensorsInto(model, ReadSafeTensors(options.init_path), options.init_path,
                                                             /*depth_bn_from_shared=*/true, options.init_grow);
      if (lead) std::printf("calica train: weights initialised from %s\n", options.init_path.c_str());
      if (lead && !grown.empty()) {
        std::string names;
        for (const std::string& n : grown) names += (names.empty() ? "" : ", ") + n;
        std::printf("calica train: %zu tensors new or widened (the file lacks them): %s\n", grown.size(),
                     names.c_str());
      }
    }
    if (lead) std::ofstream(csv) << "epoch,step,lr,train_loss,train_lf,train_lxi,train_lq,train_lt,train_nll,val_loss,"
                          "val_rot_axis_mean_deg,val_trans_axis_mean_m,val_f_err_px,val_xi_err,elapsed_s,samples_per_s,"
                          "val_lf,val_lxi,val_lq,val_lt\n";
  }
  if (group) {
    // Every rank resumes from the same step (a shared run folder), then
    // starts from rank 0's weights.
    torch::Tensor steps = torch::tensor({static_cast<double>(step), -static_cast<double>(step)}, torch::kDouble);
    group->AllReduceMax(steps, "the resume check");
    if (steps[0].item<double>() != -steps[1].item<double>())
      throw InputError(ckpt, "", "rank " + std::to_string(dist.rank) + " starts at step " + std::to_string(step) +
                                     " but another rank at a different one (is the run folder shared by every rank?)");
    BroadcastState(model, *group);
  }
  model->train();
  std::signal(SIGINT, OnSigint);
  double sum[6] = {0, 0, 0, 0, 0, 0};
  int64_t n_epoch_steps = 0, samples = 0;
  const double t_start = elapsed();
  const int64_t start_step = step;
  // Progress (core/progress.h): a bar on a terminal, else a line every 30 s
  // through calica's logger (shown with --verbose).
  ProgressReporter progress("calica train", static_cast<int>(total), "steps", lead, 30.0);
  progress.Resume(static_cast<int>(start_step));
  int code = 0;
  while (step < total) {
    // Labels are generated in this thread: a second thread running torch ops
    // doubles the OpenMP teams, which on a loaded 2-core machine cost more
    // (measured 3.0 vs 7.2 samples/s) than the ~25 % that overlap would win.
    if (group) group->set_context("step " + std::to_string(step));
    // This rank's part of the global batch.
    std::vector<std::pair<int, uint64_t>> items = schedule.Items(step);
    const size_t global_n = items.size();
    int mine_begin = 0, mine_end = static_cast<int>(global_n);
    ShardRange(static_cast<int>(global_n), dist.rank, dist.world_size, &mine_begin, &mine_end);
    items = std::vector<std::pair<int, uint64_t>>(items.begin() + mine_begin, items.begin() + mine_end);
    const double share = static_cast<double>(items.size()) / global_n;
    Batch b = MakeBatch(data.train, items, config, /*augment=*/true);
    const int64_t this_step = step;
    const double lr = LearningRate(config.train, this_step, total);
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
    Outputs o = model->forward(b.rgb, b.depth);
    LossTerms l = ComputeLoss(o, TargetsFromLabels(b.labels, b.believed, config), config);
    opt.zero_grad();
    // The global batch's mean loss is the share-weighted sum of the ranks'.
    (group ? l.total * share : l.total).backward();
    if (group) AllReduceGradients(params, *group, "the gradient all-reduce");
    opt.step();
    double vals[6] = {l.total.item<double>(), l.lf.item<double>(), l.lxi.item<double>(), l.lq.item<double>(), l.lt.item<double>(), l.nll.item<double>()};
    if (group) {
      // The global batch's losses, and whether any rank was interrupted.
      torch::Tensor sums = torch::zeros({7}, torch::kDouble);
      for (int i = 0; i < 6; ++i) sums[i] = vals[i] * share;
      sums[6] = g_interrupted ? 1.0 : 0.0;
      group->AllReduceSum(sums, "the loss all-reduce");
      for (int i = 0; i < 6; ++i) vals[i] = sums[i].item<double>();
      if (sums[6].item<double>() > 0) g_interrupted = true;
    }
    const double lt = vals[0];
    if (!std::isfinite(lt)) throw ConfigError(options.config_path + ": training diverged (loss is not finite) at step " + std::to_string(step) + "; lower train.lr");
    for (int i = 0; i < 6; ++i) sum[i] += vals[i];
    ++n_epoch_steps;
    samples += static_cast<int64_t>(global_n);
    ++step;
    const double now = elapsed();
    const double rate = samples / std::max(1e-9, now - t_start);
    const int64_t epoch = this_step / schedule.steps_per_epoch();
    char note[160];
    std::snprintf(note, sizeof(note), "epoch %lld loss %.4f lr %.2e %.1f samples/s", static_cast<long long>(epoch + 1),
                  sum[0] / n_epoch_steps, lr, rate);
    progress.Update(static_cast<int>(step), note);
    const bool epoch_end = step % schedule.steps_per_epoch() == 0 || step == total;
    if (epoch_end) {
      const ValMetrics v = Validate(model, data.val, config, group.get());
      if (lead) {
        std::ofstream out(csv, std::ios::app);
        out << epoch + 1 << ',' << step << ',' << lr;
        for (double s : sum) out << ',' << s / n_epoch_steps;
        out << ',' << v.loss << ',' << v.rot_deg << ',' << v.trans_m << ',' << v.f_px << ',' << v.xi << ',' << now << ','
            << rate << ',' << v.lf << ',' << v.lxi << ',' << v.lq << ',' << v.lt << '\n';
        if (progress.on_terminal() && step != total) std::fprintf(stderr, "\n");
        std::printf("calica train: epoch %lld loss %.4f val_loss %.4f val rot %.3f deg trans %.4f m f %.2f px xi %.4f\n",
                     static_cast<long long>(epoch + 1), sum[0] / n_epoch_steps, v.loss, v.rot_deg, v.trans_m, v.f_px, v.xi);
      }
      std::fill(sum, sum + 6, 0.0);
      n_epoch_steps = 0;
    }
    if (lead && (epoch_end || step % config.train.checkpoint_every == 0 || g_interrupted)) {
      SaveCheckpoint(ckpt, model, opt, step, config.yaml);
      model->eval();
      SaveModel(options.out_path, model);
      model->train();
    }
    if (g_interrupted) {
      if (lead) std::fprintf(stderr, "\ncalica train: interrupted at step %lld; checkpoint %s, model %s (continue with --resume)\n",
                   static_cast<long long>(step), ckpt.c_str(), options.out_path.c_str());
      code = 130;
      break;
    }
  }
  std::signal(SIGINT, SIG_DFL);
  if (code == 0 && lead) {
    model->eval();
    SaveModel(options.out_path, model);
    std::printf("calica train: done, %lld steps, %.0f s, model %s\n", static_cast<long long>(step), elapsed(),
                 options.out_path.c_str());
  }
  // Done together: no rank leaves while rank 0 (the store's host) writes.
  if (group) group->Barrier("the final barrier");
  return code;
}

}  // namespace calica
