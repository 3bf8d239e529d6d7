#include "bench/net_bench.h"

#include <chrono>
#include <cstdio>

#include "calica/net/net.h"
#include "calica/net/weights.h"
#include "core/random.h"

namespace calica {
using namespace calica::net;

namespace {

double Seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

// A KITTI-sized synthetic base frame: random texture, 120 000 points on a
// box around the car (as many as an HDL-64 sweep), KITTI camera.
BaseFrame SyntheticFrame(const NetConfig& config) {
  Calibration theta;  // KITTI defaults: 1242 x 375, f 721.5
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;  // camera x right = -lidar y, y down = -lidar z, z forward = lidar x
  theta.cam_from_lidar = Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(0, -0.08, -0.27));
  cv::Mat img(theta.height, theta.width, CV_8UC3);
  cv::randu(img, 0, 255);
  RandomStream rs(7, 0, 0, "bench_cloud");
  const int n = 120000;
  torch::Tensor cloud = torch::empty({n, 3});
  auto a = cloud.accessor<float, 2>();
  for (int i = 0; i < n; ++i) {
    const double az = rs.Uniform(-M_PI, M_PI), el = rs.Uniform(-0.43, 0.035), r = rs.Uniform(3, 60);
    a[i][0] = static_cast<float>(r * std::cos(el) * std::cos(az));
    a[i][1] = static_cast<float>(r * std::cos(el) * std::sin(az));
    a[i][2] = static_cast<float>(r * std::sin(el));
  }
  NetConfig c = config;
  c.gates.enabled = false;
  return MakeBaseFrame(img, cloud, theta, c);
}

}  // namespace

std::string NetBenchResult::Report() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "net: input %dx%d, %d threads\n"
                "  inference      %.2f ms/frame (batch 1)\n"
                "  training       %.1f samples/s (batch %d)\n"
                "  label gen      %.1f samples/s (one thread; %.1fx the training rate)\n",
                width, height, threads, infer_ms_per_frame, train_samples_per_s, batch, label_samples_per_s,
                label_samples_per_s / std::max(1e-9, train_samples_per_s));
  return buf;
}

NetBenchResult RunNetBench(const NetBenchOptions& o) {
  NetConfig config = LoadNetConfig(o.config_path.empty() ? std::string(CALICA_NET_DEFAULT_CONFIG) : o.config_path);
  torch::set_num_threads(o.threads);
  torch::manual_seed(1);
  CalicaNet model = o.model_path.empty() ? CalicaNet(config) : LoadModel(o.model_path);
  config = model->config();
  NetBenchResult r;
  r.width = config.model.input_width;
  r.height = config.model.input_height;
  r.batch = config.train.batch_size;
  r.threads = o.threads;
  const BaseFrame base = SyntheticFrame(config);

  // Label generation, single-threaded (the data loader's share of the cores
  // is measured separately from the trainer's).
  {
    torch::set_num_threads(1);
    MakeSample(base, DrawDeviation(config, base.theta0, 0), config, DrawRigRotation(config, 0));  // warm-up
    const auto t = std::chrono::steady_clock::now();
    for (int i = 0; i < o.label_samples; ++i)
      MakeSample(base, DrawDeviation(config, base.theta0, i + 1), config, DrawRigRotation(config, i + 1));
    r.label_samples_per_s = o.label_samples / Seconds(t);
    torch::set_num_threads(o.threads);
  }
  std::vector<torch::Tensor> rgb, depth;
  std::vector<Correction> labels;
  std::vector<Calibration> believed;
  for (int i = 0; i < config.train.batch_size; ++i) {
    Sample s = MakeSample(base, DrawDeviation(config, base.theta0, 100 + i), config, DrawRigRotation(config, 100 + i));
    rgb.push_back(s.rgb);
    depth.push_back(s.depth);
    labels.push_back(s.label);
    believed.push_back(s.believed);
  }
  const torch::Tensor brgb = torch::stack(rgb), bdepth = torch::stack(depth);
  {
    torch::NoGradGuard ng;
    model->eval();
    const torch::Tensor x = brgb.narrow(0, 0, 1), d = bdepth.narrow(0, 0, 1);
    for (int i = 0; i < 3; ++i) model->forward(x, d);
    const auto t = std::chrono::steady_clock::now();
    for (int i = 0; i < o.infer_iterations; ++i) model->forward(x, d);
    r.infer_ms_per_frame = 1000.0 * Seconds(t) / o.infer_iterations;
  }
  {
    model->train();
    std::vector<torch::Tensor> params;
    for (auto& p : model->parameters())
      if (p.requires_grad()) params.push_back(p);
    torch::optim::Adam opt(params, torch::optim::AdamOptions(config.train.lr));
    const Targets tg = TargetsFromLabels(labels, believed, config);
    auto step = [&] {
      LossTerms l = ComputeLoss(model->forward(brgb, bdepth), tg, config);
      opt.zero_grad();
      l.total.backward();
      opt.step();
    };
    step();
    const auto t = std::chrono::steady_clock::now();
    for (int i = 0; i < o.train_steps; ++i) step();
    r.train_samples_per_s = o.train_steps * config.train.batch_size / Seconds(t);
  }
  return r;
}

}  // namespace calica
