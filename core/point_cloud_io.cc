#include "core/point_cloud_io.h"

#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstdint>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/point_cloud_parse.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

using point_cloud_internal::CheckFinite;
using point_cloud_internal::IsLittleEndian;

static_assert(sizeof(float) == 4, "KITTI .bin stores float32");
constexpr size_t kBytesPerPoint = 16;

size_t CheckedBinSize(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read file size");
  if (size == 0) throw InputError(path, "", "empty file, expected float32 x,y,z,reflectance points");
  if (size % kBytesPerPoint != 0)
    throw InputError(path, "byte " + std::to_string(size - size % kBytesPerPoint),
                     "size " + std::to_string(size) + " bytes is not a multiple of 16 (float32 x,y,z,reflectance)");
  return static_cast<size_t>(size / kBytesPerPoint);
}

pcl::PointCloud<pcl::PointXYZI> ToPcl(const LidarCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZI> out;
  out.resize(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    out[i].x = cloud[i].x;
    out[i].y = cloud[i].y;
    out[i].z = cloud[i].z;
    out[i].intensity = cloud[i].reflectance;
  }
  out.width = static_cast<uint32_t>(cloud.size());
  out.height = 1;
  out.is_dense = true;
  return out;
}

// PCL prints its own diagnostics; the app promises one line per error.
void QuietPcl() { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }

void CheckReadable(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  if (fs::file_size(path, ec) == 0) throw InputError(path, "", "empty file");
}

// The whole file (its own size is what it justifies, see point_cloud_parse.h);
// InputError if it is not a readable, non-empty regular file.
std::string ReadWholeFile(const std::string& path) {
  CheckReadable(path);
  std::error_code ec;
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read file size");
  std::string buf(static_cast<size_t>(size), '\0');
  std::ifstream in(path, std::ios::binary);
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!in || static_cast<size_t>(in.gcount()) != buf.size()) throw InputError(path, "", "short read");
  return buf;
}

}  // namespace

size_t VelodyneBinPointCount(const std::string& path) { return CheckedBinSize(path); }

LidarCloud ReadVelodyneBin(const std::string& path) {
  const size_t n = CheckedBinSize(path);
  static_assert(sizeof(LidarPoint) == kBytesPerPoint, "LidarPoint must match the .bin layout");
  if (!IsLittleEndian()) throw InputError(path, "", "big-endian hosts are not supported");
  LidarCloud cloud(n);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(cloud.data()), static_cast<std::streamsize>(n * kBytesPerPoint));
  if (!in || static_cast<size_t>(in.gcount()) != n * kBytesPerPoint) throw InputError(path, "", "short read");
  CheckFinite(cloud, path);
  return cloud;
}

void WriteVelodyneBin(const std::string& path, const LidarCloud& cloud) {
  CheckFinite(cloud, path);
  if (!IsLittleEndian()) throw InputError(path, "", "big-endian hosts are not supported");
  WriteFileAtomically(path, std::string(reinterpret_cast<const char*>(cloud.data()), cloud.size() * kBytesPerPoint));
}

// The PCD / PLY readers are calica's own parsers (point_cloud_parse.h says
// why not PCL's); the writers are PCL's.
LidarCloud ReadPcd(const std::string& path) { return point_cloud_internal::ParsePcd(path, ReadWholeFile(path)); }

void WritePcd(const std::string& path, const LidarCloud& cloud) {
  CheckFinite(cloud, path);
  QuietPcl();
  const auto pcl_cloud = ToPcl(cloud);
  WriteAtomically(path, [&](const std::string& tmp) {
    pcl::PCDWriter writer;
    if (writer.writeBinary(tmp, pcl_cloud) < 0) throw InputError(path, "", "cannot write PCD file");
  });
}

LidarCloud ReadPly(const std::string& path) { return point_cloud_internal::ParsePly(path, ReadWholeFile(path)); }

void WritePly(const std::string& path, const LidarCloud& cloud) {
  CheckFinite(cloud, path);
  QuietPcl();
  const auto pcl_cloud = ToPcl(cloud);
  WriteAtomically(path, [&](const std::string& tmp) {
    pcl::PLYWriter writer;
    if (writer.write(tmp, pcl_cloud, /*binary=*/true, /*use_camera=*/false) < 0)
      throw InputError(path, "", "cannot write PLY file");
  });
}

LidarCloud ReadPointCloud(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".bin") return ReadVelodyneBin(path);
  if (ext == ".pcd") return ReadPcd(path);
  if (ext == ".ply") return ReadPly(path);
  throw InputError(path, "", "unknown point cloud extension '" + ext + "' (expected .bin, .pcd or .ply)");
}

}  // namespace calica
