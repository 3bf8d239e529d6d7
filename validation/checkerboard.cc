#include "validation/checkerboard.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/camera_models.h"
#include "core/atomic_file.h"
#include "core/calib_json.h"
#include "core/dataset.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json_io.h"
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

namespace {

// Intensity model of an X-junction in a blurred image: two straight edges
// through the corner c with unit normals n1(a1), n2(a2), each a step blurred
// by a Gaussian of sigma s; the checker pattern is the product of the two
// signed steps: I(x) = mid + amp * E(n1 . (x - c)) * E(n2 . (x - c)),
// E(t) = erf(t / (sqrt(2) s)). Fitting it to the (linear, pre-blurred)
// pixels around a corner locates it to ~0.007 px on ideal area-sampled
// images and ~0.02 px on 16-spp renders, where cv::cornerSubPix leaves
// 0.07-0.09 px RMSE (measured against the projected 3-D corners).
struct XJunctionCost {
  XJunctionCost(double x, double y, double value) : x_(x), y_(y), value_(value) {}

  template <typename T>
  bool operator()(const T* centre, const T* angles, const T* shape, T* residual) const {
    const T dx = T(x_) - centre[0], dy = T(y_) - centre[1];
    const T t1 = cos(angles[0]) * dx + sin(angles[0]) * dy;
    const T t2 = cos(angles[1]) * dx + sin(angles[1]) * dy;
    const T k = T(M_SQRT1_2) / shape[0];
    residual[0] = shape[1] + shape[2] * erf(t1 * k) * erf(t2 * k) - T(value_);
    return true;
  }

  const double x_, y_, value_;
};

constexpr double kPreBlurSigmaPx = 1.0;

// Linear luminance (Rec. 709 weights) of an 8-bit sRGB BGR image, CV_64F in
// [0, 1]. The corner model is a blurred area average, which holds for
// radiance, not for gamma-encoded codes: fitting it to sRGB codes biased
// corners by ~0.04 px (measured on ideal renders with a 2.2 gamma).
cv::Mat LinearLuminance(const cv::Mat& bgr) {
  double eotf[256];
  for (int i = 0; i < 256; ++i) {
    const double c = i / 255.0;
    eotf[i] = c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  }
  cv::Mat out(bgr.size(), CV_64F);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      out.at<double>(y, x) = 0.0722 * eotf[p[0]] + 0.7152 * eotf[p[1]] + 0.2126 * eotf[p[2]];
    }
  }
  return out;
}

// Edge normal angle of the line through `a` and `b` [rad].
double NormalAngle(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  return std::atan2(d.x(), -d.y());
}

// Refines each corner of a rows x cols grid by fitting XJunctionCost to the
// pixels within a disc around it (radius 0.4 of the local corner spacing, so
// no neighbouring corner is inside). Initial edge directions come from the
// neighbouring corners. A corner whose fit fails or moves more than 1 px
// keeps its input position.
void RefineCornersByModelFit(const cv::Mat& linear, int rows, int cols, std::vector<cv::Point2f>* corners) {
  // A Gaussian pre-blur makes every edge profile close to an erf whatever
  // its angle: without it an axis-aligned edge of an area-sampled image is a
  // one-pixel ramp, and the erf's sigma trades against the edge position.
  cv::Mat image;
  cv::GaussianBlur(linear, image, cv::Size(0, 0), kPreBlurSigmaPx);
  const std::vector<cv::Point2f> input = *corners;
  auto at = [&](int i, int j) { return Eigen::Vector2d(input[i * cols + j].x, input[i * cols + j].y); };
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const Eigen::Vector2d p = at(i, j);
      const Eigen::Vector2d row_a = at(i, std::max(j - 1, 0)), row_b = at(i, std::min(j + 1, cols - 1));
      const Eigen::Vector2d col_a = at(std::max(i - 1, 0), j), col_b = at(std::min(i + 1, rows - 1), j);
      const double spacing = std::min((row_b - row_a).norm() / (row_a == p || row_b == p ? 1 : 2),
                                      (col_b - col_a).norm() / (col_a == p || col_b == p ? 1 : 2));
      const double radius = std::clamp(0.4 * spacing, 2.5, 12.0);
      const int x0 = static_cast<int>(std::floor(p.x() - radius)), x1 = static_cast<int>(std::ceil(p.x() + radius));
      const int y0 = static_cast<int>(std::floor(p.y() - radius)), y1 = static_cast<int>(std::ceil(p.y() + radius));
      if (x0 < 0 || y0 < 0 || x1 >= image.cols || y1 >= image.rows) continue;

      double centre[2] = {p.x(), p.y()};
      double angles[2] = {NormalAngle(row_a, row_b), NormalAngle(col_a, col_b)};
      double shape[3] = {kPreBlurSigmaPx, 0.5, 0.0};  // sigma [px], mid, amp
      // Start mid and amp by linear least squares at the initial geometry.
      Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
      Eigen::Vector2d atb = Eigen::Vector2d::Zero();
      ceres::Problem problem;
      int pixels = 0;
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          if (Eigen::Vector2d(x - p.x(), y - p.y()).squaredNorm() > radius * radius) continue;
          const double v = image.at<double>(y, x);
          const double k = M_SQRT1_2 / shape[0];
          const double e = std::erf((std::cos(angles[0]) * (x - p.x()) + std::sin(angles[0]) * (y - p.y())) * k) *
                           std::erf((std::cos(angles[1]) * (x - p.x()) + std::sin(angles[1]) * (y - p.y())) * k);
          ata += Eigen::Vector2d(1, e) * Eigen::Vector2d(1, e).transpose();
          atb += Eigen::Vector2d(1, e) * v;
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<XJunctionCost, 1, 2, 2, 3>(new XJunctionCost(x, y, v)),
                                   nullptr, centre, angles, shape);
          ++pixels;
        }
      }
      if (pixels < 12 || std::abs(ata.determinant()) < 1e-9) continue;
      const Eigen::Vector2d mid_amp = ata.ldlt().solve(atb);
      shape[1] = mid_amp[0];
      shape[2] = mid_amp[1];
      problem.SetParameterLowerBound(shape, 0, 0.5 * kPreBlurSigmaPx);
      problem.SetParameterUpperBound(shape, 0, 4.0 * kPreBlurSigmaPx);
      ceres::Solver::Options options;
      options.linear_solver_type = ceres::DENSE_QR;
      options.max_num_iterations = 50;
      options.function_tolerance = 1e-12;
      options.parameter_tolerance = 1e-10;
      options.num_threads = 1;
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
      const Eigen::Vector2d refined(centre[0], centre[1]);
      if (summary.IsSolutionUsable() && (refined - p).norm() < 1.0)
        (*corners)[i * cols + j] = cv::Point2f(static_cast<float>(refined.x()), static_cast<float>(refined.y()));
    }
  }
}

}  // namespace

std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboards(const std::string& image_path, const BoardGeometry& board,
                                                              int max_boards) {
  const cv::Mat bgr = ReadImageBgr8(image_path);
  return DetectCheckerboards(bgr, board, max_boards);
}

std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboards(const cv::Mat& bgr, const BoardGeometry& board,
                                                              int max_boards) {
  CALICA_CHECK(bgr.type() == CV_8UC3);
  cv::Mat image;
  cv::cvtColor(bgr, image, cv::COLOR_BGR2GRAY);
  const cv::Mat original = image.clone();  // refinement on unmasked pixels
  const cv::Mat linear = LinearLuminance(bgr);
  const cv::Size pattern(board.cols, board.rows);
  std::vector<std::vector<Eigen::Vector2d>> out;
  for (int b = 0; b < max_boards; ++b) {
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(image, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
      break;
    cv::cornerSubPix(original, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    RefineCornersByModelFit(linear, board.rows, board.cols, &corners);
    std::vector<Eigen::Vector2d> det;
    for (const auto& c : corners) det.emplace_back(c.x, c.y);
    // Paint the board over (grey) so the next search finds another one: the
    // corner grid extrapolated by two squares on every side covers the outer
    // squares and the white margin, and little of any neighbouring board.
    auto grid = [&](int i, int j) { return det[static_cast<size_t>(i * board.cols + j)]; };
    const int r = board.rows - 1, c = board.cols - 1;
    auto outer = [&](int i, int j, int di, int dj) {
      const Eigen::Vector2d q = grid(i, j) + 2.0 * (grid(i, j) - grid(i + di, j)) + 2.0 * (grid(i, j) - grid(i, j + dj));
      return cv::Point(cvRound(q.x()), cvRound(q.y()));
    };
    const std::vector<cv::Point> hull = {outer(0, 0, 1, 1), outer(0, c, 1, -1), outer(r, c, -1, -1), outer(r, 0, -1, 1)};
    cv::fillConvexPoly(image, hull, cv::Scalar(128));
    out.push_back(std::move(det));
  }
  return out;
}

namespace {

// Residual of one corner: detection - project(cam_from_board * corner),
// projected by the model's table row; intrinsics = [f, cx, cy, xi] (xi held
// at 0 for a model without xi), distortion = Calibration::k.
struct CornerCost {
  CornerCost(CameraModelId model, const Eigen::Vector3d& corner, const Eigen::Vector2d& detection)
      : model_(model), corner_(corner), detection_(detection) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* q_xyzw, const T* t, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> trans(t);
    const Eigen::Matrix<T, 3, 1> p = q * corner_.cast<T>() + trans;
    T params[kMaxCameraParams];
    AssembleCameraParams(model_, intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3], distortion, params);
    T uv[2];
    if (!ProjectWith(model_, params, p.data(), uv)) return false;
    residual[0] = uv[0] - T(detection_.x());
    residual[1] = uv[1] - T(detection_.y());
    return true;
  }

  static ceres::CostFunction* Create(CameraModelId model, const Eigen::Vector3d& corner,
                                     const Eigen::Vector2d& detection) {
    return new ceres::AutoDiffCostFunction<CornerCost, 2, 4, 4, 4, 3>(new CornerCost(model, corner, detection));
  }

  const CameraModelId model_;
  const Eigen::Vector3d corner_;
  const Eigen::Vector2d detection_;
};

// Pose of one board by PnP on the rays of the detections under the current
// intrinsics (rays turned into z = 1 coordinates, so any central model works).
std::optional<Rigid3d> InitialPose(const std::vector<Eigen::Vector3d>& corners, const std::vector<Eigen::Vector2d>& det,
                                   CameraModelId model, const CameraParams& params) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> normalised;
  for (size_t i = 0; i < det.size(); ++i) {
    const auto ray = CamFromImg(model, params.data(), det[i]);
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
            const std::vector<Rigid3d>& poses, CameraModelId model, const CameraParams& params, int* count) {
  const auto corners = board.CornersInBoard();
  double sum = 0;
  int n = 0;
  for (size_t v = 0; v < det.size(); ++v) {
    for (size_t i = 0; i < det[v].size(); ++i) {
      const auto uv = ImgFromCam(model, params.data(), poses[v] * corners[i]);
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
  return Rmse(board, detections, cam_from_board, intrinsics.model, intrinsics.Params(), nullptr);
}

namespace {

// Each detection of view v moved along its ray from recorded[v]'s lens into
// truth's: pi_truth(pi_recorded^-1(d)). nullopt where one does not unproject
// or project.
std::optional<std::vector<std::vector<Eigen::Vector2d>>> MoveDetections(
    const std::vector<std::vector<Eigen::Vector2d>>& detections, const std::vector<Calibration>& recorded,
    const Calibration& truth) {
  CALICA_CHECK(detections.size() == recorded.size());
  const CameraParams pt = truth.Params();
  std::vector<std::vector<Eigen::Vector2d>> moved(detections.size());
  for (size_t v = 0; v < detections.size(); ++v) {
    const CameraParams pr = recorded[v].Params();
    for (const Eigen::Vector2d& d : detections[v]) {
      const auto ray = CamFromImg(recorded[v].model, pr.data(), d);
      const auto uv = ray ? ImgFromCam(truth.model, pt.data(), *ray) : std::nullopt;
      if (!uv) return std::nullopt;
      moved[v].push_back(*uv);
    }
  }
  return moved;
}

}  // namespace

double ReprojectionRmseForTruth(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                const std::vector<Rigid3d>& cam_from_board, const std::vector<Calibration>& recorded,
                                const Calibration& predicted, const Calibration& truth) {
  const auto moved = MoveDetections(detections, recorded, truth);
  if (!moved) return std::numeric_limits<double>::infinity();
  return ReprojectionRmse(board, *moved, cam_from_board, predicted);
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
  const CameraModelId model = start.model;
  const bool has_xi = CameraModelHasXi(model);
  CameraParams best{};
  std::vector<Rigid3d> best_poses;
  double best_rmse = std::numeric_limits<double>::infinity();
  const double size = std::max(start.width, start.height);
  for (int s = 0; s < 40; ++s) {
    const double f = size * 0.1 * std::pow(50.0, s / 39.0);  // 0.1x .. 5x the image size
    Calibration trial = start;
    trial.f = f;
    trial.xi = has_xi ? options.initial_xi : 0.0;
    trial.k = {0, 0, 0, 0};
    const CameraParams params = trial.Params();
    std::vector<Rigid3d> poses;
    for (const auto& d : detections) {
      const auto pose = InitialPose(corners, d, model, params);
      if (!pose) break;
      poses.push_back(*pose);
    }
    if (poses.size() != detections.size()) continue;
    const double rmse = Rmse(board, detections, poses, model, params, nullptr);
    if (rmse < best_rmse) {
      best_rmse = rmse;
      best = params;
      best_poses = poses;
    }
  }
  if (!std::isfinite(best_rmse)) return result;

  // 2) Joint refinement: intrinsics (f, cx, cy, xi), distortion, poses.
  double intrinsics[4] = {best[0], best[1], best[2], has_xi ? best[3] : 0.0};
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
      problem.AddResidualBlock(CornerCost::Create(model, corners[i], detections[v][i]), nullptr, intrinsics, distortion,
                               qs[v].coeffs().data(), ts[v].data());
    }
    problem.SetManifold(qs[v].coeffs().data(), new ceres::EigenQuaternionManifold);
  }
  if (has_xi) problem.SetParameterLowerBound(intrinsics, 3, 0.0);
  else problem.SetManifold(intrinsics, new ceres::SubsetManifold(4, {3}));  // xi = 0
  const int num_distortion = CameraModelNumDistortion(model);
  if (!options.estimate_distortion || num_distortion == 0) {
    problem.SetParameterBlockConstant(distortion);
  } else if (num_distortion < 4) {
    std::vector<int> unused;
    for (int i = num_distortion; i < 4; ++i) unused.push_back(i);
    problem.SetManifold(distortion, new ceres::SubsetManifold(4, unused));
  }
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
  result.rmse_px = Rmse(board, detections, result.cam_from_board, model, result.intrinsics.Params(), &result.num_corners);
  result.converged = summary.IsSolutionUsable() && std::isfinite(result.rmse_px);
  return result;
}

std::string CheckerboardResult::BriefReport() const {
  std::ostringstream os;
  const bool usm = intrinsics.model == CameraModelId::kUsm;
  os << "checkerboard" << (usm ? "" : " (" + CameraModelName(intrinsics.model) + ")") << ": " << num_views << " views, " << num_corners << " corners, f=" << intrinsics.f
     << " xi=" << intrinsics.xi << " cx=" << intrinsics.cx << " cy=" << intrinsics.cy << " eps0=" << rmse_px << " px"
     << (converged ? "" : " (NOT converged)");
  if (opencv) {
    os << "; " << (usm ? std::string("cv::omnidir") : opencv->method) << ": f=" << opencv->f << " xi=" << opencv->xi << " cx=" << opencv->cx << " cy=" << opencv->cy
       << " rms=" << opencv->rms_px << " px, max rel. diff " << opencv->max_relative_difference;
    if (!opencv->message.empty()) os << " (" << opencv->message << ")";
  }
  return os.str();
}

namespace {

// A frame of a RESULT.json to score (SequenceCheckerboardOptions::score_path).
struct ScoredFrame {
  nlohmann::json frame, id;
  Calibration truth, predicted, believed;
};

// The frames of the RESULT.json at `path` that have a truth. InputError
// naming the file for an unreadable file or invalid JSON, a frame without
// the keys, a theta of another image size than width x height, or no frame
// with a truth.
std::vector<ScoredFrame> ReadScoredFrames(const std::string& path, int width, int height) {
  const nlohmann::json result = ParseJsonStrict(ReadFileBytes(path, "RESULT.json"), path);
  if (!result.is_object() || !result.contains("frames") || !result["frames"].is_array())
    throw InputError(path, "", "not a RESULT.json of calica calibrate (no frames list)");
  std::vector<ScoredFrame> frames;
  for (const auto& f : result["frames"]) {
    if (!f.is_object() || !f.contains("truth") || f["truth"].is_null()) continue;
    const std::string where = "frame " + (f.contains("frame") ? f["frame"].dump() : std::string("?"));
    if (!f.contains("predicted") || !f.contains("believed")) throw InputError(path, where, "no predicted or believed theta");
    ScoredFrame s{f.value("frame", nlohmann::json(-1)), f.value("id", nlohmann::json("")),
                  CalibrationFromJson(f["truth"], path, where + ".truth"),
                  CalibrationFromJson(f["predicted"], path, where + ".predicted"),
                  CalibrationFromJson(f["believed"], path, where + ".believed")};
    for (const Calibration* c : {&s.truth, &s.predicted, &s.believed})
      if (c->width != width || c->height != height)
        throw InputError(path, where, "image size " + std::to_string(c->width) + "x" + std::to_string(c->height) +
                                          " differs from the board recording's " + std::to_string(width) + "x" +
                                          std::to_string(height));
    frames.push_back(std::move(s));
  }
  if (frames.empty()) throw InputError(path, "", "no frame with a true theta to score");
  return frames;
}

// CALIB.json "scored": per frame eps_pred, eps_believed and eps_truth (the
// floor: the true lens at the baseline's poses, not eps0, since the poses
// were fitted with the baseline's intrinsics), pooled over frames as the RMS.
nlohmann::ordered_json ScoreFrames(const std::string& path, const std::vector<ScoredFrame>& frames,
                                   const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                   const std::vector<Rigid3d>& cam_from_board, const std::vector<Calibration>& view_truth) {
  nlohmann::ordered_json per_frame = nlohmann::ordered_json::array();
  double sum_pred = 0, sum_believed = 0, sum_truth = 0;
  int n = 0;
  const double inf = std::numeric_limits<double>::infinity();
  for (const ScoredFrame& f : frames) {
    // The corners as the frame's true lens sees them, once for the three scores.
    const auto moved = MoveDetections(detections, view_truth, f.truth);
    auto score = [&](const Calibration& c) { return moved ? ReprojectionRmse(board, *moved, cam_from_board, c) : inf; };
    const double ep = score(f.predicted), eb = score(f.believed), et = score(f.truth);
    // A corner outside a lens's image (a theta far off) is reported as -1
    // and left out of the pooled RMS, as DESIGN.md does for the image metrics.
    per_frame.push_back({{"frame", f.frame},
                         {"id", f.id},
                         {"eps_pred_px", std::isfinite(ep) ? ep : -1.0},
                         {"eps_believed_px", std::isfinite(eb) ? eb : -1.0},
                         {"eps_truth_px", std::isfinite(et) ? et : -1.0}});
    if (std::isfinite(ep) && std::isfinite(eb) && std::isfinite(et)) {
      sum_pred += ep * ep;
      sum_believed += eb * eb;
      sum_truth += et * et;
      ++n;
    }
  }
  nlohmann::ordered_json j;
  j["result"] = path;
  j["frames"] = static_cast<int>(per_frame.size());
  j["frames_pooled"] = n;
  j["eps_pred_px"] = n ? std::sqrt(sum_pred / n) : -1.0;
  j["eps_believed_px"] = n ? std::sqrt(sum_believed / n) : -1.0;
  j["eps_truth_px"] = n ? std::sqrt(sum_truth / n) : -1.0;
  j["per_frame"] = per_frame;
  return j;
}

}  // namespace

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

  const Calibration& nominal = dataset.frames.front().nominal;
  // A bad RESULT.json fails before the detection's work.
  std::vector<ScoredFrame> scored;
  if (!options.score_path.empty()) scored = ReadScoredFrames(options.score_path, nominal.width, nominal.height);

  std::vector<std::vector<Eigen::Vector2d>> detections;
  std::vector<Calibration> view_truth;  // the true intrinsics of each view's frame (its nominal without a truth)
  int frames = 0;
  for (const DatasetFrame& frame : dataset.frames) {
    if (options.max_frames > 0 && frames >= options.max_frames) break;
    ++frames;
    for (auto& d : DetectCheckerboards(frame.image_path, board)) {
      detections.push_back(std::move(d));
      view_truth.push_back(frame.truth ? *frame.truth : frame.nominal);
    }
  }
  if (detections.empty()) throw InputError(options.data, "", "no checkerboard found in " + std::to_string(frames) + " frames");
  Calibration start = nominal;  // size and principal point; f, xi are searched
  CheckerboardResult result = CalibrateCheckerboard(board, detections, start, options.calibration);
  result.intrinsics.cam_from_lidar = nominal.cam_from_lidar;
  // The USM check (cv::omnidir) compares without distortion only.
  const bool comparable = start.model != CameraModelId::kUsm || !options.calibration.estimate_distortion;
  if (options.cross_check_opencv && result.converged && comparable)
    result.opencv = CrossCheckWithOpenCv(board, detections, start, result, options.calibration.estimate_distortion);

  nlohmann::ordered_json j;
  j["theta"] = CalibrationToJson(result.intrinsics);
  j["eps0_px"] = result.rmse_px;
  j["views"] = result.num_views;
  j["corners"] = result.num_corners;
  j["frames"] = frames;
  j["converged"] = result.converged;
  j["board"] = {{"rows", board.rows}, {"cols", board.cols}, {"square_m", board.square_m}};
  nlohmann::ordered_json poses = nlohmann::ordered_json::array();
  for (const Rigid3d& p : result.cam_from_board) poses.push_back(RigidToJson(p));
  j["cam_from_board"] = poses;
  j["solver"] = result.solver_report;
  if (result.opencv) j[OpenCvCrossCheckKey(result.opencv->model)] = OpenCvCrossCheckJson(*result.opencv);
  if (!std::isfinite(result.rmse_px)) throw InputError(options.data, "", "checkerboard calibration failed: " + result.BriefReport());
  if (!options.score_path.empty())
    j["scored"] = ScoreFrames(options.score_path, scored, board, detections, result.cam_from_board, view_truth);
  WriteFileAtomically(options.out, j.dump(2) + "\n");
  return result;
}

}  // namespace calica
