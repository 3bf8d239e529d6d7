#include "validation/checkerboard.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/camera_models.h"
#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "scenes/description.h"

namespace calica {

std::vector<Eigen::Vector3d> BoardGeometry::CornersInBoard() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(static_cast<size_t>(rows) * cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) out.emplace_back(j * square_m, i * square_m, 0.0);
  return out;
}

std::string BoardGeometry::Check() const {
  if (rows < 2 || cols < 2) return "board rows and cols must be >= 2 (inner corners)";
  if (!(square_m > 0) || !std::isfinite(square_m)) return "board square_m must be > 0";
  return "";
}

std::string CheckerboardOptions::Check() const {
  if (!(initial_xi >= 0) || !std::isfinite(initial_xi)) return "initial_xi must be >= 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  return "";
}

std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboards(const std::string& image_path, const BoardGeometry& board,
                                                              int max_boards) {
  cv::Mat image = cv::imread(image_path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw InputError(image_path, "", "not a readable image");
  const cv::Mat original = image.clone();  // sub-pixel refinement on unmasked pixels
  const cv::Size pattern(board.cols, board.rows);
  std::vector<std::vector<Eigen::Vector2d>> out;
  for (int b = 0; b < max_boards; ++b) {
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(image, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
      break;
    cv::cornerSubPix(original, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    std::vector<Eigen::Vector2d> det;
    std::vector<cv::Point> hull_input;
    for (const auto& c : corners) {
      det.emplace_back(c.x, c.y);
      hull_input.emplace_back(cvRound(c.x), cvRound(c.y));
    }
    out.push_back(std::move(det));
    // Paint the board (its corner hull grown by half a hull size: the outer
    // squares and the margin) so the next search finds another one.
    cv::Rect r = cv::boundingRect(hull_input);
    r = cv::Rect(r.x - r.width / 4, r.y - r.height / 4, r.width * 3 / 2, r.height * 3 / 2) &
        cv::Rect(0, 0, image.cols, image.rows);
    image(r).setTo(128);
  }
  return out;
}

namespace {

// Residual of one corner: detection - project(cam_from_board * corner).
struct CornerCost {
  CornerCost(const Eigen::Vector3d& corner, const Eigen::Vector2d& detection) : corner_(corner), detection_(detection) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* q_xyzw, const T* t, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> trans(t);
    const Eigen::Matrix<T, 3, 1> p = q * corner_.cast<T>() + trans;
    const T params[8] = {intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3],
                         distortion[0], distortion[1], distortion[2], distortion[3]};
    T uv[2];
    if (!UsmModel::Project(params, p.data(), uv)) return false;
    residual[0] = uv[0] - T(detection_.x());
    residual[1] = uv[1] - T(detection_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& corner, const Eigen::Vector2d& detection) {
    return new ceres::AutoDiffCostFunction<CornerCost, 2, 4, 4, 4, 3>(new CornerCost(corner, detection));
  }

  const Eigen::Vector3d corner_;
  const Eigen::Vector2d detection_;
};

// Pose of one board by PnP on the rays of the detections under the current
// intrinsics (rays turned into z = 1 coordinates, so any central model works).
std::optional<Rigid3d> InitialPose(const std::vector<Eigen::Vector3d>& corners, const std::vector<Eigen::Vector2d>& det,
                                   const std::array<double, 8>& params) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> normalised;
  for (size_t i = 0; i < det.size(); ++i) {
    const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), det[i]);
    if (!ray || ray->z() < 1e-3) continue;
    object.emplace_back(corners[i].x(), corners[i].y(), corners[i].z());
    normalised.emplace_back(ray->x() / ray->z(), ray->y() / ray->z());
  }
  if (object.size() < 6) return std::nullopt;
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, normalised, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE))
    return std::nullopt;
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rot;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) rot(a, b) = r.at<double>(a, b);
  return Rigid3d(Eigen::Quaterniond(rot), Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

double Rmse(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& det,
            const std::vector<Rigid3d>& poses, const std::array<double, 8>& params, int* count) {
  const auto corners = board.CornersInBoard();
  double sum = 0;
  int n = 0;
  for (size_t v = 0; v < det.size(); ++v) {
    for (size_t i = 0; i < det[v].size(); ++i) {
      const auto uv = ImgFromCam(CameraModelId::kUsm, params.data(), poses[v] * corners[i]);
      if (!uv) return std::numeric_limits<double>::infinity();
      sum += (*uv - det[v][i]).squaredNorm();
      ++n;
    }
  }
  if (count) *count = n;
  return n ? std::sqrt(sum / n) : std::numeric_limits<double>::infinity();
}

}  // namespace

double ReprojectionRmse(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                        const std::vector<Rigid3d>& cam_from_board, const Calibration& intrinsics) {
  CALICA_CHECK(detections.size() == cam_from_board.size());
  return Rmse(board, detections, cam_from_board, intrinsics.UsmParams(), nullptr);
}

CheckerboardResult CalibrateCheckerboard(const BoardGeometry& board,
                                         const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                         const Calibration& start, const CheckerboardOptions& options) {
  CALICA_CHECK(board.Check().empty());
  CALICA_CHECK(options.Check().empty());
  const auto corners = board.CornersInBoard();
  for (const auto& d : detections) CALICA_CHECK(d.size() == corners.size());
  CheckerboardResult result;
  result.intrinsics = start;
  result.num_views = static_cast<int>(detections.size());
  if (detections.empty()) return result;

  // 1) Initial focal length: a log-spaced sweep at xi = initial_xi, each
  //    candidate scored by the RMSE after per-view PnP (Mei's method fixes
  //    xi = 1 and estimates f from lines; a sweep is simpler and as robust).
  std::array<double, 8> best{};
  std::vector<Rigid3d> best_poses;
  double best_rmse = std::numeric_limits<double>::infinity();
  const double size = std::max(start.width, start.height);
  for (int s = 0; s < 40; ++s) {
    const double f = size * 0.1 * std::pow(50.0, s / 39.0);  // 0.1x .. 5x the image size
    const std::array<double, 8> params = {f, start.cx, start.cy, options.initial_xi, 0, 0, 0, 0};
    std::vector<Rigid3d> poses;
    for (const auto& d : detections) {
      const auto pose = InitialPose(corners, d, params);
      if (!pose) break;
      poses.push_back(*pose);
    }
    if (poses.size() != detections.size()) continue;
    const double rmse = Rmse(board, detections, poses, params, nullptr);
    if (rmse < best_rmse) {
      best_rmse = rmse;
      best = params;
      best_poses = poses;
    }
  }
  if (!std::isfinite(best_rmse)) return result;

  // 2) Joint refinement: intrinsics (f, cx, cy, xi), distortion, poses.
  double intrinsics[4] = {best[0], best[1], best[2], best[3]};
  double distortion[4] = {0, 0, 0, 0};
  std::vector<Eigen::Quaterniond> qs;
  std::vector<Eigen::Vector3d> ts;
  for (const auto& p : best_poses) {
    qs.push_back(p.rotation);
    ts.push_back(p.translation);
  }
  ceres::Problem problem;
  for (size_t v = 0; v < detections.size(); ++v) {
    for (size_t i = 0; i < corners.size(); ++i) {
      problem.AddResidualBlock(CornerCost::Create(corners[i], detections[v][i]), nullptr, intrinsics, distortion,
                               qs[v].coeffs().data(), ts[v].data());
    }
    problem.SetManifold(qs[v].coeffs().data(), new ceres::EigenQuaternionManifold);
  }
  problem.SetParameterLowerBound(intrinsics, 3, 0.0);
  if (!options.estimate_distortion) problem.SetParameterBlockConstant(distortion);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-15;
  solver.gradient_tolerance = 1e-15;
  solver.parameter_tolerance = 1e-15;
  solver.num_threads = 1;  // deterministic
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result.solver_report = summary.BriefReport();

  result.intrinsics.f = intrinsics[0];
  result.intrinsics.cx = intrinsics[1];
  result.intrinsics.cy = intrinsics[2];
  result.intrinsics.xi = intrinsics[3];
  for (int i = 0; i < 4; ++i) result.intrinsics.k[i] = distortion[i];
  for (size_t v = 0; v < detections.size(); ++v) result.cam_from_board.emplace_back(qs[v], ts[v]);
  result.rmse_px = Rmse(board, detections, result.cam_from_board, result.intrinsics.UsmParams(), &result.num_corners);
  result.converged = summary.IsSolutionUsable() && std::isfinite(result.rmse_px);
  return result;
}

std::string CheckerboardResult::BriefReport() const {
  std::ostringstream os;
  os << "checkerboard: " << num_views << " views, " << num_corners << " corners, f=" << intrinsics.f
     << " xi=" << intrinsics.xi << " cx=" << intrinsics.cx << " cy=" << intrinsics.cy << " eps0=" << rmse_px << " px"
     << (converged ? "" : " (NOT converged)");
  return os.str();
}

}  // namespace calica

namespace calica {

CheckerboardResult RunSequenceCheckerboard(const SequenceCheckerboardOptions& options) {
  if (const std::string e = options.calibration.Check(); !e.empty()) throw ConfigError("checkerboard: " + e);
  const Dataset dataset = OpenDataset(options.data);
  if (dataset.kind != DatasetKind::kCalicaSequence)
    throw InputError(options.data, "", "not a calica sequence (calica checkerboard needs scene.yaml and calib_usm.json)");
  const std::string scene_yaml = (std::filesystem::path(options.data) / "scene.yaml").string();
  const SceneDescription scene = LoadSceneDescription(scene_yaml);
  if (scene.kind != SceneKind::kCheckerboard)
    throw InputError(scene_yaml, "", "scene is not a checkerboard scene");
  BoardGeometry board;
  board.rows = scene.checkerboard.squares_y - 1;
  board.cols = scene.checkerboard.squares_x - 1;
  board.square_m = scene.checkerboard.square_m;
  if (const std::string e = board.Check(); !e.empty()) throw InputError(scene_yaml, "", e);

  std::vector<std::vector<Eigen::Vector2d>> detections;
  int frames = 0;
  for (const DatasetFrame& frame : dataset.frames) {
    if (options.max_frames > 0 && frames >= options.max_frames) break;
    ++frames;
    for (auto& d : DetectCheckerboards(frame.image_path, board)) detections.push_back(std::move(d));
  }
  if (detections.empty()) throw InputError(options.data, "", "no checkerboard found in " + std::to_string(frames) + " frames");
  const Calibration& nominal = dataset.frames.front().nominal;
  Calibration start = nominal;  // size and principal point; f, xi are searched
  CheckerboardResult result = CalibrateCheckerboard(board, detections, start, options.calibration);
  result.intrinsics.cam_from_lidar = nominal.cam_from_lidar;

  nlohmann::ordered_json j;
  j["theta"] = CalibrationToJson(result.intrinsics);
  j["eps0_px"] = result.rmse_px;
  j["views"] = result.num_views;
  j["corners"] = result.num_corners;
  j["frames"] = frames;
  j["converged"] = result.converged;
  j["board"] = {{"rows", board.rows}, {"cols", board.cols}, {"square_m", board.square_m}};
  nlohmann::ordered_json poses = nlohmann::ordered_json::array();
  for (const Rigid3d& p : result.cam_from_board)
    poses.push_back({{"q", {p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()}},
                     {"t", {p.translation.x(), p.translation.y(), p.translation.z()}}});
  j["cam_from_board"] = poses;
  j["solver"] = result.solver_report;
  if (!std::isfinite(result.rmse_px)) throw InputError(options.data, "", "checkerboard calibration failed: " + result.BriefReport());
  WriteFileAtomically(options.out, j.dump(2) + "\n");
  return result;
}

}  // namespace calica
