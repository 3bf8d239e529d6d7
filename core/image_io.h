// Images: 8-bit PNG through OpenCV and float EXR with named channels and
// header attributes (the camera pose, strings) through OpenEXR.
//
// Pixel convention: the centre of the top-left pixel is (0, 0) (OpenCV).
// Colour images are held in OpenCV's BGR channel order in memory; on disk a
// PNG is ordinary RGB.
//
// EXR pose attributes: an Imath::M44d holds a rigid a_from_b transform in
// Imath's row-vector convention, i.e. the transpose of the 4x4 matrix
// [R t; 0 1]: m[3][0..2] is the translation (what OpenEXR's own
// worldToCamera/worldToNDC attributes and pbrt do). Attribute names follow
// a_from_b, e.g. "world_from_camera".
#pragma once

#include <map>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/rigid3.h"

namespace calica {

// The cv::Mat that cv::imread(IMREAD_UNCHANGED) gives (BGR[A], 8 or 16
// bit). PNG files are decoded with libpng directly (image_io.cc says why;
// at most 32768 px a side and 2^27 pixels), so libpng never prints on
// stderr; its warnings go to calica's logger (core/log.h). Throws InputError
// "not a readable image" (with libpng's reason for a PNG) when the file
// cannot be decoded, and, when `expected_size` is given (width x height), an
// error naming got/expected sizes.
cv::Mat ReadImage(const std::string& path, std::optional<cv::Size> expected_size = std::nullopt);
// ReadImage as 8-bit BGR (what cv::imread(IMREAD_COLOR) gives): grey and
// BGRA converted; an image of more than 8 bits is an InputError.
cv::Mat ReadImageBgr8(const std::string& path);
// Width and height from the PNG IHDR chunk without decoding the pixels.
cv::Size ReadPngSize(const std::string& path);
// Writes a PNG (8- or 16-bit, 1/3/4 channels) atomically.
void WritePng(const std::string& path, const cv::Mat& image);

// A float EXR image: channels by name, each a CV_32FC1 of size width x height.
struct ExrImage {
  int width = 0;
  int height = 0;
  std::map<std::string, cv::Mat> channels;
  std::map<std::string, Rigid3d> poses;         // M44d attributes, a_from_b
  std::map<std::string, std::string> strings;   // string attributes

  // InputError naming `path` (the file it came from) if `name` is missing.
  const cv::Mat& Channel(const std::string& name, const std::string& path = "") const;
};

// Writes all channels as 32-bit float (ZIP compression) with the poses and
// strings in the header. Channels must all be CV_32FC1 of width x height and
// contain no NaN (throws ConfigError otherwise: writing them would be a bug).
void WriteExr(const std::string& path, const ExrImage& image);

// Reads a scan-line or tiled EXR. All channels are converted to float unless
// `channels` is non-empty, in which case only those are read and a missing
// one throws InputError naming the file and the channel. M44d attributes
// whose rotation is not orthonormal (1e-6) are rejected.
ExrImage ReadExr(const std::string& path, const std::vector<std::string>& channels = {});

// Depth files (SEQ/depth_02/data/N.exr, DESIGN.md "Data layout"): one float
// channel of camera z-depth [m], 0 where there is none. It is named "Y" so
// that cv::imread(path, IMREAD_ANYDEPTH | IMREAD_ANYCOLOR) (and Python's cv2)
// reads the depth in metres as a CV_32FC1 (OpenCV 4.6 reads a lone "Z"
// channel as zeros); files written before that hold a "Z" channel.
inline constexpr const char* kDepthChannel = "Y";
inline constexpr const char* kLegacyDepthChannel = "Z";

// The depth of a depth file (CV_32FC1, metres): its "Y" channel, else a
// legacy "Z" channel. *header, when given, receives the whole file (poses,
// strings, channels). InputError naming the file if it holds neither.
cv::Mat ReadDepthExr(const std::string& path, ExrImage* header = nullptr);

}  // namespace calica
