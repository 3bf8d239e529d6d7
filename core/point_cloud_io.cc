#include "core/point_cloud_io.h"

#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

static_assert(sizeof(float) == 4, "KITTI .bin stores float32");
constexpr size_t kBytesPerPoint = 16;

bool IsLittleEndian() {
  const uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

void CheckFinite(const LidarCloud& cloud, const std::string& path) {
  for (size_t i = 0; i < cloud.size(); ++i) {
    const LidarPoint& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.reflectance))
      throw InputError(path, "point " + std::to_string(i), "non-finite value (NaN or Inf) in point " + std::to_string(i));
  }
}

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

LidarCloud FromPcl(const pcl::PointCloud<pcl::PointXYZI>& in, const std::string& path) {
  LidarCloud out(in.size());
  for (size_t i = 0; i < in.size(); ++i) out[i] = {in[i].x, in[i].y, in[i].z, in[i].intensity};
  CheckFinite(out, path);
  return out;
}

// PCL prints its own diagnostics; the app promises one line per error.
void QuietPcl() { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }

void CheckReadable(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  if (fs::file_size(path, ec) == 0) throw InputError(path, "", "empty file");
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

LidarCloud ReadPcd(const std::string& path) {
  CheckReadable(path);
  QuietPcl();
  pcl::PointCloud<pcl::PointXYZI> cloud;
  pcl::PCDReader reader;
  // PCL 1.13's PCDReader::read dereferences an empty field list (segfault)
  // when the header parses without FIELDS, e.g. for a text file that is not a
  // PCD at all; check the header first (fields x y z, points, binary size).
  {
    pcl::PCLPointCloud2 header;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, data_type = 0;
    unsigned int data_offset = 0;
    int rc = -1;
    try {
      rc = reader.readHeader(path, header, origin, orientation, version, data_type, data_offset);
    } catch (const std::exception& e) {
      throw InputError(path, "", std::string("not a readable PCD file: ") + e.what());
    }
    if (rc < 0) throw InputError(path, "", "not a readable PCD file (bad header)");
    bool has_x = false, has_y = false, has_z = false;
    for (const auto& f : header.fields) {
      has_x |= f.name == "x";
      has_y |= f.name == "y";
      has_z |= f.name == "z";
    }
    if (!has_x || !has_y || !has_z) throw InputError(path, "", "not a PCD file with fields x y z");
    const uint64_t points = uint64_t(header.width) * header.height;
    if (points == 0) throw InputError(path, "", "PCD file has no points");
    std::error_code ec;
    if (data_type == 1 && fs::file_size(path, ec) < data_offset + points * header.point_step)
      throw InputError(path, "byte " + std::to_string(data_offset), "PCD binary data shorter than its header says");
  }
  int rc = -1;
  try {
    rc = reader.read(path, cloud);
  } catch (const std::exception& e) {  // PCL throws pcl::IOException for some malformed headers
    throw InputError(path, "", std::string("not a readable PCD file: ") + e.what());
  }
  if (rc < 0) throw InputError(path, "", "not a readable PCD file with x y z intensity");
  return FromPcl(cloud, path);
}

void WritePcd(const std::string& path, const LidarCloud& cloud) {
  CheckFinite(cloud, path);
  QuietPcl();
  const auto pcl_cloud = ToPcl(cloud);
  WriteAtomically(path, [&](const std::string& tmp) {
    pcl::PCDWriter writer;
    if (writer.writeBinary(tmp, pcl_cloud) < 0) throw InputError(path, "", "cannot write PCD file");
  });
}

LidarCloud ReadPly(const std::string& path) {
  CheckReadable(path);
  QuietPcl();
  pcl::PointCloud<pcl::PointXYZI> cloud;
  pcl::PLYReader reader;
  int rc = -1;
  try {
    rc = reader.read(path, cloud);
  } catch (const std::exception& e) {  // PCL throws pcl::IOException for some malformed headers
    throw InputError(path, "", std::string("not a readable PLY file: ") + e.what());
  }
  if (rc < 0) throw InputError(path, "", "not a readable PLY file with x y z intensity");
  return FromPcl(cloud, path);
}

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
