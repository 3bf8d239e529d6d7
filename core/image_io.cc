#include "core/image_io.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfMatrixAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfCompressionAttribute.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace calica {

namespace fs = std::filesystem;

namespace {

std::string SizeText(const cv::Size& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

Imath::M44d ToImath(const Rigid3d& a_from_b) {
  const Eigen::Matrix<double, 3, 4> m = a_from_b.ToMatrix();
  Imath::M44d out;  // identity
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out[c][r] = m(r, c);  // transpose: row-vector convention
  return out;
}

std::optional<Rigid3d> FromImath(const Imath::M44d& in) {
  Eigen::Matrix<double, 3, 4> m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = in[c][r];
  if (!m.allFinite()) return std::nullopt;
  const Eigen::Matrix3d r = m.leftCols<3>();
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || r.determinant() < 0) return std::nullopt;
  if (in[0][3] != 0 || in[1][3] != 0 || in[2][3] != 0 || in[3][3] != 1) return std::nullopt;
  return Rigid3d::FromMatrix(m);
}

}  // namespace

cv::Mat ReadImage(const std::string& path, std::optional<cv::Size> expected_size) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  if (fs::file_size(path, ec) == 0) throw InputError(path, "", "empty file, not a readable image");
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) throw InputError(path, "", "not a readable image");
  if (expected_size && image.size() != *expected_size)
    throw InputError(path, "", "image size " + SizeText(image.size()) + ", expected " + SizeText(*expected_size));
  return image;
}

cv::Size ReadPngSize(const std::string& path) {
  // Hand-written on purpose: listing a KITTI split needs each image's size and
  // decoding 7000 PNGs for it would take minutes. The PNG signature is 8
  // bytes, then the IHDR chunk: length (4), "IHDR" (4), width, height (4 each,
  // big-endian) - RFC 2083 section 4.1.1.
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "not a readable file");
  unsigned char b[24] = {};
  in.read(reinterpret_cast<char*>(b), sizeof(b));
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (in.gcount() != 24 || std::memcmp(b, kSignature, 8) != 0 || std::memcmp(b + 12, "IHDR", 4) != 0)
    throw InputError(path, "", "not a readable image (no PNG signature/IHDR)");
  auto be32 = [&](int o) { return (uint32_t(b[o]) << 24) | (uint32_t(b[o + 1]) << 16) | (uint32_t(b[o + 2]) << 8) | b[o + 3]; };
  const uint32_t w = be32(16), h = be32(20);
  if (w == 0 || h == 0 || w > (1u << 20) || h > (1u << 20)) throw InputError(path, "byte 16", "implausible PNG size");
  return cv::Size(static_cast<int>(w), static_cast<int>(h));
}

void WritePng(const std::string& path, const cv::Mat& image) {
  if (image.empty()) throw ConfigError("WritePng " + path + ": empty image");
  if (image.depth() != CV_8U && image.depth() != CV_16U)
    throw ConfigError("WritePng " + path + ": PNG holds 8- or 16-bit images");
  WriteAtomically(path, [&](const std::string& tmp) {
    bool ok = false;
    try {
      ok = cv::imwrite(tmp, image);
    } catch (const cv::Exception& e) {
      throw InputError(path, "", std::string("cannot write PNG: ") + e.what());
    }
    if (!ok) throw InputError(path, "", "cannot write PNG");
  });
}

const cv::Mat& ExrImage::Channel(const std::string& name, const std::string& path) const {
  const auto it = channels.find(name);
  if (it == channels.end()) throw InputError(path, "channel " + name, "missing EXR channel '" + name + "'");
  return it->second;
}

void WriteExr(const std::string& path, const ExrImage& image) {
  if (image.width <= 0 || image.height <= 0) throw ConfigError("WriteExr " + path + ": empty image");
  if (image.channels.empty()) throw ConfigError("WriteExr " + path + ": no channels");
  std::map<std::string, cv::Mat> contiguous;
  for (const auto& [name, mat] : image.channels) {
    if (mat.type() != CV_32FC1 || mat.cols != image.width || mat.rows != image.height)
      throw ConfigError("WriteExr " + path + ": channel " + name + " must be CV_32FC1 of " + std::to_string(image.width) +
                        "x" + std::to_string(image.height));
    if (!cv::checkRange(mat)) throw ConfigError("WriteExr " + path + ": channel " + name + " contains NaN or Inf");
    contiguous[name] = mat.isContinuous() ? mat : mat.clone();
  }
  Imf::Header header(image.width, image.height);
  header.compression() = Imf::ZIP_COMPRESSION;
  for (const auto& [name, mat] : contiguous) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
  for (const auto& [name, pose] : image.poses) header.insert(name, Imf::M44dAttribute(ToImath(pose)));
  for (const auto& [name, text] : image.strings) header.insert(name, Imf::StringAttribute(text));
  Imf::FrameBuffer fb;
  const size_t x_stride = sizeof(float), y_stride = sizeof(float) * image.width;
  for (const auto& [name, mat] : contiguous)
    fb.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(mat.ptr<float>())), x_stride, y_stride));
  WriteAtomically(path, [&](const std::string& tmp) {
    try {
      Imf::OutputFile file(tmp.c_str(), header);
      file.setFrameBuffer(fb);
      file.writePixels(image.height);
    } catch (const std::exception& e) {
      throw InputError(path, "", std::string("cannot write EXR: ") + e.what());
    }
  });
}

ExrImage ReadExr(const std::string& path, const std::vector<std::string>& channels) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  ExrImage out;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i dw = header.dataWindow();
    const int64_t w = int64_t(dw.max.x) - dw.min.x + 1, h = int64_t(dw.max.y) - dw.min.y + 1;
    if (w <= 0 || h <= 0 || w > (1 << 20) || h > (1 << 20) || w * h > (int64_t(1) << 31))
      throw InputError(path, "", "implausible EXR data window");
    out.width = static_cast<int>(w);
    out.height = static_cast<int>(h);
    std::vector<std::string> names = channels;
    if (names.empty())
      for (auto it = header.channels().begin(); it != header.channels().end(); ++it) names.push_back(it.name());
    Imf::FrameBuffer fb;
    for (const std::string& name : names) {
      if (!header.channels().findChannel(name))
        throw InputError(path, "channel " + name, "missing EXR channel '" + name + "'");
      if (out.channels.count(name)) continue;
      cv::Mat& mat = out.channels[name];
      mat.create(out.height, out.width, CV_32FC1);
      fb.insert(name, Imf::Slice::Make(Imf::FLOAT, mat.ptr<float>(), dw));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    for (auto it = header.begin(); it != header.end(); ++it) {
      if (const auto* m = dynamic_cast<const Imf::M44dAttribute*>(&it.attribute())) {
        const auto pose = FromImath(m->value());
        if (!pose) throw InputError(path, std::string("attribute ") + it.name(), "M44d attribute is not a rigid transform");
        out.poses[it.name()] = *pose;
      } else if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) {
        out.strings[it.name()] = s->value();
      }
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, "", std::string("not a readable EXR file: ") + e.what());
  }
  return out;
}

}  // namespace calica
