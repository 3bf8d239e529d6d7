// RefineOptions::Check and the parameter-group names (calica/refine/refine.h).
#include <cmath>
#include <string>

#include "calica/refine/refine.h"

namespace calica {

std::string RefineOptions::Check() const {
  if (!(canny_low > 0 && canny_high >= canny_low)) return "refine: need 0 < canny_low <= canny_high";
  if (!(clahe_clip_limit >= 0 && clahe_clip_limit <= 40)) return "refine: clahe_clip_limit must be in [0, 40] (0: off)";
  if (clahe_tiles < 1 || clahe_tiles > 64) return "refine: clahe_tiles must be in [1, 64]";
  if (caps_px.empty()) return "refine: caps_px must list at least one cap";
  for (double c : caps_px)
    if (!(c >= 1 && c <= 200)) return "refine: each of caps_px must be in [1, 200] px";
  if (!(min_jump_m > 0 && rel_jump >= 0 && rel_jump < 1)) return "refine: need min_jump_m > 0, 0 <= rel_jump < 1";
  if (!(azimuth_bin_deg >= 0.01 && azimuth_bin_deg <= 5 && elevation_bin_deg >= 0.01 && elevation_bin_deg <= 5))
    return "refine: bin sizes must be in [0.01, 5] deg";
  if (max_gap_bins < 1 || max_gap_bins > 50) return "refine: max_gap_bins must be in [1, 50]";
  if (!(max_row_gap_deg > 0 && max_row_gap_deg <= 10)) return "refine: max_row_gap_deg must be in (0, 10]";
  if (max_points_per_frame < 10) return "refine: max_points_per_frame must be >= 10";
  if (!(scan_g_range >= 0 && scan_g_range < 0.9 && scan_g_step > 0)) return "refine: need 0 <= scan_g_range < 0.9, scan_g_step > 0";
  if (!(scan_xi_max >= 0 && scan_xi_max <= 5 && scan_xi_step > 0)) return "refine: need 0 <= scan_xi_max <= 5, scan_xi_step > 0";
  if (!(max_trans_offset_m > 0 && max_trans_offset_m <= 10)) return "refine: max_trans_offset_m must be in (0, 10]";
  if (!(scan_rot_deg >= 0 && scan_rot_deg <= 30 && scan_rot_step_deg > 0)) return "refine: need 0 <= scan_rot_deg <= 30, scan_rot_step_deg > 0";
  if (place_frames < 0 || place_frames > 100) return "refine: place_frames must be in [0, 100]";
  if (global_candidates < 1 || global_candidates > 20) return "refine: global_candidates must be in [1, 20]";
  if (max_iterations < 1 || max_iterations > 1000) return "refine: max_iterations must be in [1, 1000]";
  if (!(max_alignment_ratio > 0)) return "refine: max_alignment_ratio must be > 0";
  if (!(covariance_inflation >= 1)) return "refine: covariance_inflation must be >= 1";
  if (!(view_decorrelation_deg > 0 && view_decorrelation_deg <= 10)) return "refine: view_decorrelation_deg must be in (0, 10]";
  if (!(max_sigma_rot_deg > 0 && max_sigma_trans_m > 0 && max_sigma_g_rel > 0 && max_sigma_xi > 0))
    return "refine: the sigma limits must be > 0";
  if (min_edge_points < 1) return "refine: min_edge_points must be >= 1";
  if (threads < 1 || threads > 256) return "refine: threads must be in [1, 256]";
  if (max_intensity_points < 100) return "refine: max_intensity_points must be >= 100";
  if (!(min_nid_gain >= 0 && min_nid_gain < 1)) return "refine: min_nid_gain must be in [0, 1)";
  if (!(nid_rot_deg > 0 && nid_rot_deg <= 10 && nid_g_range > 0 && nid_g_range < 0.9))
    return "refine: need 0 < nid_rot_deg <= 10, 0 < nid_g_range < 0.9";
  return "";
}

const char* RefineGroupName(int group) {
  static const char* kNames[kRefineGroups] = {"rotation", "translation", "g", "xi"};
  return group >= 0 && group < kRefineGroups ? kNames[group] : "?";
}

}  // namespace calica
