#include "core/image_io.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfMatrixAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfCompressionAttribute.h>
#include <jpeglib.h>
#include <png.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/exr_header.h"
#include "core/log.h"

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

namespace {

// PNG files are decoded here with libpng rather than through cv::imread:
// OpenCV 4.6's PNG decoder creates its libpng reader without error or
// warning callbacks, so libpng prints "libpng error: ..." / "libpng
// warning: ..." on stderr itself before calica's one-line error (or even on
// success). Silencing that from outside would mean redirecting the process's
// stderr (racy with other threads' output), and checking the file with
// libpng first would still let OpenCV print the warnings again. So
// DecodePng repeats OpenCV's own IMREAD_UNCHANGED decode (grfmt_png.cpp:
// the same types and libpng transforms, hence the same cv::Mat) with
// callbacks of calica's: errors become the InputError text, warnings go to
// calica's logger (shown with --verbose).
struct PngReader {
  const std::string* path = nullptr;
  const std::string* bytes = nullptr;
  size_t offset = 0;
  png_bytep* rows = nullptr;  // malloc'ed row table while decoding
  char error[200] = "";
};

// The largest image either decoder (PNG, JPEG) will allocate.
constexpr uint32_t kMaxDecodedSide = 1u << 15;       // pixels per side
constexpr uint64_t kMaxDecodedPixels = 1ull << 27;   // width x height
constexpr uintmax_t kMaxImageFileBytes = uintmax_t(1) << 30;

void PngReadBytes(png_structp png, png_bytep out, png_size_t n) {
  auto* r = static_cast<PngReader*>(png_get_io_ptr(png));
  if (n > r->bytes->size() - r->offset) png_error(png, "unexpected end of file");
  std::memcpy(out, r->bytes->data() + r->offset, n);
  r->offset += n;
}

[[noreturn]] void PngError(png_structp png, png_const_charp message) {
  auto* r = static_cast<PngReader*>(png_get_error_ptr(png));
  std::snprintf(r->error, sizeof(r->error), "%s", message);
  png_longjmp(png, 1);
}

void PngWarning(png_structp png, png_const_charp message) {
  const auto* r = static_cast<const PngReader*>(png_get_error_ptr(png));
  Log(LogLevel::kWarning, "libpng", *r->path + ": " + message);
}

// OpenCV's PngDecoder::readHeader: the cv::Mat type IMREAD_UNCHANGED gives.
int PngMatType(png_structp png, png_infop info) {
  const int color = png_get_color_type(png, info), depth = png_get_bit_depth(png, info);
  int channels = 1;
  if (color == PNG_COLOR_TYPE_RGB || color == PNG_COLOR_TYPE_PALETTE) {
    png_bytep trans = nullptr;
    int num_trans = 0;
    png_color_16p trans_values = nullptr;
    png_get_tRNS(png, info, &trans, &num_trans, &trans_values);
    channels = num_trans > 0 ? 4 : 3;
  } else if (color == PNG_COLOR_TYPE_GRAY_ALPHA || color == PNG_COLOR_TYPE_RGB_ALPHA) {
    channels = 4;
  }
  return CV_MAKETYPE(depth == 16 ? CV_16U : CV_8U, channels);
}

// OpenCV's PngDecoder::readData transforms for a Mat of `type`.
void SetPngTransforms(png_structp png, png_infop info, int type) {
  const int color = png_get_color_type(png, info), depth = png_get_bit_depth(png, info);
  const int channels = CV_MAT_CN(type);
  if (depth == 16) png_set_swap(png);  // little-endian host
  if (channels < 4) png_set_strip_alpha(png); else png_set_tRNS_to_alpha(png);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((color & PNG_COLOR_MASK_COLOR) == 0 && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if ((color & PNG_COLOR_MASK_COLOR) && channels > 1) png_set_bgr(png);
  else if (channels > 1) png_set_gray_to_rgb(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
}

// Decodes into *image; false with r->error set on a libpng error. Only
// trivially destructible locals live here and none changes after setjmp
// (png_longjmp skips destructors and may lose such changes): the row table
// is r->rows, *image belongs to the caller.
bool DecodePngInto(PngReader* r, cv::Mat* image) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, r, PngError, PngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(r->error, sizeof(r->error), "out of memory");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    std::free(r->rows);
    r->rows = nullptr;
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, r, PngReadBytes);
  png_set_user_limits(png, kMaxDecodedSide, kMaxDecodedSide);
  png_read_info(png, info);
  const uint64_t pixels = uint64_t(png_get_image_width(png, info)) * png_get_image_height(png, info);
  if (pixels > kMaxDecodedPixels) png_error(png, "image larger than 2^27 pixels");
  const int type = PngMatType(png, info);
  SetPngTransforms(png, info, type);
  image->create(static_cast<int>(png_get_image_height(png, info)), static_cast<int>(png_get_image_width(png, info)), type);
  r->rows = static_cast<png_bytep*>(std::malloc(sizeof(png_bytep) * image->rows));
  if (!r->rows) png_error(png, "out of memory");
  for (int y = 0; y < image->rows; ++y) r->rows[y] = image->ptr<png_byte>(y);
  png_read_image(png, r->rows);
  png_read_end(png, nullptr);
  std::free(r->rows);
  r->rows = nullptr;
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

// False when a chunk before IEND declares more bytes than the file has left
// (a chunk: length (4, big-endian, < 2^31), type (4), data, CRC (4)). libpng
// allocates a chunk's declared length before it reads the data (a 57-byte
// file declaring a 1.3 GB sPLT chunk cost it 6 s and 1.5 GB, found by
// fuzz_image); a chunk that runs past the end is libpng's "unexpected end of
// file" anyway, so this only refuses such files sooner.
bool PngChunksFitInFile(const std::string& bytes) {
  size_t pos = 8;
  while (pos + 8 <= bytes.size()) {
    uint32_t length = 0;
    for (int i = 0; i < 4; ++i) length = (length << 8) | static_cast<unsigned char>(bytes[pos + i]);
    if (length > 0x7fffffffu || uint64_t(length) + 12 > bytes.size() - pos) return false;
    if (bytes.compare(pos + 4, 4, "IEND") == 0) return true;
    pos += 12 + size_t(length);
  }
  return true;  // no IEND, or a partial chunk header: libpng decides
}

// JPEG files are decoded here with libjpeg(-turbo) rather than through
// cv::imdecode, for the reasons PNG is (OpenCV lets libjpeg print "Corrupt
// JPEG data: ..." on stderr) and one more: libjpeg only warns about corrupt
// or missing entropy data and then decodes the declared frame from nothing,
// so a 242-byte file declaring 16724 x 18756 px cost OpenCV's path a 941 MB
// image and 5 s (found by fuzz_image). Here a warning ends the decode like an
// error, the declared size is checked before anything is allocated (at most
// kMaxDecodedSide a side and kMaxDecodedPixels in all, as for PNG), and libjpeg's own
// memory is capped. Otherwise it is OpenCV's IMREAD_UNCHANGED decode
// (grfmt_jpeg.cpp): libjpeg's defaults, 1 channel for greyscale files, BGR
// (JCS_EXT_BGR) for colour ones, no EXIF rotation; so the same cv::Mat.
struct JpegError {
  jpeg_error_mgr mgr;  // first: libjpeg hands back a pointer to it
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = "";
};

[[noreturn]] void JpegFail(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// msg_level -1 is a warning (corrupt data, premature end of file): fatal
// here; trace messages (>= 0) are dropped.
void JpegMessage(j_common_ptr cinfo, int msg_level) {
  if (msg_level < 0) JpegFail(cinfo);
}

constexpr long kMaxJpegLibraryBytes = 512l << 20;  // libjpeg's own buffers (progressive coefficients)

// Decodes into *image; false with e->message set. As in DecodePngInto, no
// non-trivial local lives across setjmp: *image belongs to the caller.
bool DecodeJpegInto(const std::string& bytes, JpegError* e, cv::Mat* image) {
  jpeg_decompress_struct cinfo{};
  cinfo.err = jpeg_std_error(&e->mgr);
  e->mgr.error_exit = JpegFail;
  e->mgr.emit_message = JpegMessage;
  if (setjmp(e->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  cinfo.mem->max_memory_to_use = kMaxJpegLibraryBytes;
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (cinfo.image_width > kMaxDecodedSide || cinfo.image_height > kMaxDecodedSide ||
      uint64_t(cinfo.image_width) * cinfo.image_height > kMaxDecodedPixels) {
    std::snprintf(e->message, sizeof(e->message), "%ux%u px, larger than 2^27 pixels", cinfo.image_width,
                  cinfo.image_height);
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  const bool grey = cinfo.num_components == 1;
  if (!grey && cinfo.jpeg_color_space != JCS_YCbCr && cinfo.jpeg_color_space != JCS_RGB) {
    std::snprintf(e->message, sizeof(e->message), "colour space %d (CMYK / YCCK) not read", int(cinfo.jpeg_color_space));
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  cinfo.out_color_space = grey ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_start_decompress(&cinfo);
  image->create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width), grey ? CV_8UC1 : CV_8UC3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = image->ptr<JSAMPLE>(static_cast<int>(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

// JPEG's start-of-image marker and the first marker's prefix (ITU T.81 B.1.1.2).
bool HasJpegSignature(const std::string& bytes) {
  return bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF && static_cast<unsigned char>(bytes[1]) == 0xD8 &&
         static_cast<unsigned char>(bytes[2]) == 0xFF;
}

bool HasPngSignature(const std::string& bytes) {
  return bytes.size() >= 8 && png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0;
}

}  // namespace

cv::Mat ReadImage(const std::string& path, std::optional<cv::Size> expected_size) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", "not a readable file");
  if (fs::file_size(path, ec) == 0) throw InputError(path, "", "empty file, not a readable image");
  if (fs::file_size(path, ec) > kMaxImageFileBytes) throw InputError(path, "", "larger than 1 GiB, not an image calica reads");
  const std::string bytes = ReadFileBytes(path);
  cv::Mat image;
  if (HasPngSignature(bytes)) {
    PngReader reader;
    reader.path = &path;
    reader.bytes = &bytes;
    if (!PngChunksFitInFile(bytes)) throw InputError(path, "", "not a readable image (PNG: unexpected end of file)");
    if (!DecodePngInto(&reader, &image))
      throw InputError(path, "", std::string("not a readable image (PNG: ") + reader.error + ")");
  } else if (HasJpegSignature(bytes)) {
    // JPEG, as a camera may record (DecodeJpegInto). Every other format
    // OpenCV would sniff (DICOM through GDCM, TIFF, WebP, ...) is refused:
    // calica writes and ships only PNG, and GDCM aborts the process on a
    // malformed DICOM file (fuzz_image).
    JpegError error;
    if (!DecodeJpegInto(bytes, &error, &image))
      throw InputError(path, "", std::string("not a readable image (JPEG: ") + error.message + ")");
  } else {
    throw InputError(path, "", "not a readable image (calica reads PNG and JPEG)");
  }
  if (image.empty()) throw InputError(path, "", "not a readable image");
  if (expected_size && image.size() != *expected_size)
    throw InputError(path, "", "image size " + SizeText(image.size()) + ", expected " + SizeText(*expected_size));
  return image;
}

cv::Mat ReadImageBgr8(const std::string& path) {
  const cv::Mat image = ReadImage(path);
  if (image.depth() != CV_8U) throw InputError(path, "", "expected an 8-bit image");
  if (image.channels() == 3) return image;
  cv::Mat bgr;
  cv::cvtColor(image, bgr, image.channels() == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
  return bgr;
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
  CheckExrHeaderBounds(path);  // before OpenEXR allocates what the header declares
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

cv::Mat ReadDepthExr(const std::string& path, ExrImage* header) {
  ExrImage exr = ReadExr(path);  // a depth file holds one channel
  auto it = exr.channels.find(kDepthChannel);
  if (it == exr.channels.end()) it = exr.channels.find(kLegacyDepthChannel);
  if (it == exr.channels.end())
    throw InputError(path, "channel " + std::string(kDepthChannel),
                     "missing depth channel '" + std::string(kDepthChannel) + "' (or '" + kLegacyDepthChannel + "')");
  cv::Mat depth = it->second;
  if (header) *header = std::move(exr);
  return depth;
}

}  // namespace calica
