#include "interop/bag_bounds.h"

#include <bzlib.h>
#include <fcntl.h>
#include <roslz4/lz4s.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <vector>
#include <string>

#include "core/error.h"

namespace calica {

namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr uint8_t kOpMessageData = 0x02, kOpBagHeader = 0x03, kOpIndexData = 0x04, kOpChunk = 0x05,
                  kOpChunkInfo = 0x06, kOpConnection = 0x07;

// Bytes [pos, end) of a buffer whose first byte is at file offset `origin`
// (chunk contents: the chunk's data offset, to name a place in the file).
class Reader {
 public:
  Reader(const uint8_t* data, size_t size, const std::string& path, uint64_t origin)
      : data_(data), size_(size), path_(path), origin_(origin) {}

  size_t left() const { return size_ - pos_; }
  bool done() const { return pos_ == size_; }
  uint64_t offset() const { return origin_ + pos_; }

  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(path_, "byte " + std::to_string(offset()), "not a ROS 1 bag: " + what);
  }
  const uint8_t* Take(size_t n, const char* what) {
    if (n > left())
      Fail(std::string(what) + " of " + std::to_string(n) + " bytes runs past the end (" + std::to_string(left()) +
           " left)");
    const uint8_t* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  uint32_t U32(const char* what) {
    uint32_t v;
    std::memcpy(&v, Take(4, what), 4);  // little-endian, as the format and this machine
    return v;
  }
  Reader Sub(size_t n, const char* what) {
    const uint64_t at = offset();
    const uint8_t* p = Take(n, what);
    return Reader(p, n, path_, at);
  }
  // A length-prefixed run of `element_bytes`-sized elements.
  uint32_t Array(size_t element_bytes, const char* what) {
    const uint32_t count = U32(what);
    if (element_bytes > 0 && count > left() / element_bytes)
      Fail(std::string(what) + " of " + std::to_string(count) + " x " + std::to_string(element_bytes) +
           " bytes runs past the end (" + std::to_string(left()) + " left)");
    return count;
  }
  void String(const char* what) { Take(Array(1, what), what); }
  void Bytes(const char* what) { Take(Array(1, what), what); }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  const std::string& path_;
  uint64_t origin_;
};

// A record header: name -> value bytes.
using Fields = std::map<std::string, std::string>;

Fields ReadFields(Reader r) {
  Fields fields;
  while (!r.done()) {
    const uint32_t len = r.U32("header field length");
    const uint8_t* p = r.Take(len, "header field");
    const void* eq = std::memchr(p, '=', len);
    if (!eq) r.Fail("header field without '='");
    const size_t name_len = static_cast<const uint8_t*>(eq) - p;
    fields[std::string(reinterpret_cast<const char*>(p), name_len)] =
        std::string(reinterpret_cast<const char*>(p) + name_len + 1, len - name_len - 1);
  }
  return fields;
}

// The value of `name`, of exactly `size` bytes (0: any size).
const std::string& Field(const Fields& f, const char* name, size_t size, const Reader& at) {
  const auto it = f.find(name);
  if (it == f.end()) at.Fail(std::string("record without the field '") + name + "'");
  if (size && it->second.size() != size)
    at.Fail(std::string("field '") + name + "' has " + std::to_string(it->second.size()) + " bytes, expected " +
            std::to_string(size));
  return it->second;
}

template <typename T>
T FieldValue(const Fields& f, const char* name, const Reader& at) {
  T v;
  std::memcpy(&v, Field(f, name, sizeof(T), at).data(), sizeof(T));
  return v;
}

// ---------------------------------------------------------------------------
// Message layouts of the types calica decodes (ROS 1 serialisation: fixed
// fields packed little-endian, strings and arrays with a uint32 length).

void WalkHeader(Reader& r) {
  r.Take(12, "std_msgs/Header seq + stamp");
  r.String("header.frame_id");
}

void WalkImage(Reader& r) {
  WalkHeader(r);
  r.Take(8, "height + width");
  r.String("encoding");
  r.Take(5, "is_bigendian + step");
  r.Bytes("image data");
}

void WalkCompressedImage(Reader& r) {
  WalkHeader(r);
  r.String("format");
  r.Bytes("compressed data");
}

void WalkCameraInfo(Reader& r) {
  WalkHeader(r);
  r.Take(8, "height + width");
  r.String("distortion_model");
  r.Take(8 * size_t{r.Array(8, "D")}, "D");
  r.Take(8 * (9 + 9 + 12), "K, R, P");
  r.Take(8 + 17, "binning + roi");
}

void WalkPointCloud2(Reader& r) {
  WalkHeader(r);
  r.Take(8, "height + width");
  const uint32_t fields = r.Array(4 + 9, "fields");  // each: a name (>= 4 bytes), offset, datatype, count
  for (uint32_t i = 0; i < fields; ++i) {
    r.String("field name");
    r.Take(9, "field offset + datatype + count");
  }
  r.Take(9, "is_bigendian + point_step + row_step");
  r.Bytes("point data");
  r.Take(1, "is_dense");
}

void WalkTfMessage(Reader& r) {
  const uint32_t n = r.Array(16 + 4 + 56, "transforms");  // header >= 16, child id >= 4, transform 56
  for (uint32_t i = 0; i < n; ++i) {
    WalkHeader(r);
    r.String("child_frame_id");
    r.Take(56, "transform");
  }
}

void WalkString(Reader& r) { r.String("data"); }

const std::map<std::string, std::function<void(Reader&)>>& Walkers() {
  static const std::map<std::string, std::function<void(Reader&)>> walkers = {
      {"sensor_msgs/Image", WalkImage},
      {"sensor_msgs/CompressedImage", WalkCompressedImage},
      {"sensor_msgs/CameraInfo", WalkCameraInfo},
      {"sensor_msgs/PointCloud2", WalkPointCloud2},
      {"tf2_msgs/TFMessage", WalkTfMessage},
      {"std_msgs/String", WalkString}};
  return walkers;
}

// ---------------------------------------------------------------------------
// Records

class BagWalker {
 public:
  explicit BagWalker(const std::string& path) : path_(path) {}

  void Records(Reader r, bool in_chunk) {
    while (!r.done()) {
      const uint64_t record_at = r.offset();
      const uint32_t header_len = r.U32("record header length");
      Reader header_reader = r.Sub(header_len, "record header");
      const Fields fields = ReadFields(header_reader);
      const uint32_t data_len = r.U32("record data length");
      Reader data = r.Sub(data_len, "record data");
      const uint8_t op = FieldValue<uint8_t>(fields, "op", header_reader);
      if (!in_chunk) {
        top_records_.insert(record_at);
        if (op != kOpIndexData && op != kOpChunk) current_ = nullptr;  // index records follow their chunk
      }
      if (in_chunk && op != kOpMessageData && op != kOpConnection)
        header_reader.Fail("record op " + std::to_string(op) + " inside a chunk");
      switch (op) {
        case kOpBagHeader:
          index_pos_ = FieldValue<uint64_t>(fields, "index_pos", header_reader);
          FieldValue<uint32_t>(fields, "conn_count", header_reader);
          FieldValue<uint32_t>(fields, "chunk_count", header_reader);
          break;
        case kOpChunk:
          current_ = &chunks_[record_at];
          Chunk(fields, header_reader, data);
          break;
        case kOpConnection: Connection(fields, header_reader, data); break;
        case kOpMessageData:
          Message(fields, header_reader, data);
          if (in_chunk) current_->messages[record_at - chunk_origin_] = FieldValue<uint32_t>(fields, "conn", header_reader);
          break;
        case kOpIndexData: IndexData(fields, header_reader, data); break;
        case kOpChunkInfo: ChunkInfo(fields, header_reader, data); break;
        default: header_reader.Fail("unknown record op " + std::to_string(op));
      }
    }
  }

  // What rosbag follows from the index section: index_pos to a record, each
  // chunk info's chunk_pos to a chunk whose index records it counts exactly.
  void CheckIndex(const Reader& at) const {
    if (index_pos_ != 0 && !top_records_.count(index_pos_)) at.Fail("index_pos is not the start of a record");
    for (const auto& [chunk_pos, counts] : chunk_infos_) {
      const auto chunk = chunks_.find(chunk_pos);
      if (chunk == chunks_.end()) at.Fail("a chunk info's chunk_pos " + std::to_string(chunk_pos) + " is not a chunk");
      if (counts != chunk->second.index)
        at.Fail("the chunk info of the chunk at byte " + std::to_string(chunk_pos) +
                " counts other messages than the index records after it");
    }
  }

 private:
  void Connection(const Fields& fields, const Reader& at, const Reader& data) {
    const uint32_t conn = FieldValue<uint32_t>(fields, "conn", at);
    Field(fields, "topic", 0, at);
    const Fields info = ReadFields(data);
    // A connection appears in its first chunk and again in the index section;
    // rosbag decodes by the latter, calica walked the messages by the former.
    const std::string type = Field(info, "type", 0, data) + " " + Field(info, "md5sum", 0, data);
    const auto [it, inserted] = types_.emplace(conn, type);
    if (!inserted && it->second != type) at.Fail("connection " + std::to_string(conn) + " declared with two types");
  }

  void Message(const Fields& fields, const Reader& at, Reader data) {
    const uint32_t conn = FieldValue<uint32_t>(fields, "conn", at);
    FieldValue<uint64_t>(fields, "time", at);
    const auto type = types_.find(conn);
    if (type == types_.end()) at.Fail("message of connection " + std::to_string(conn) + " before its connection record");
    const std::string name = type->second.substr(0, type->second.find(' '));
    const auto walker = Walkers().find(name);
    if (walker == Walkers().end()) return;  // a type calica never decodes
    walker->second(data);
    if (!data.done()) data.Fail(name + " message has " + std::to_string(data.left()) + " trailing bytes");
  }

  // Entries (time, offset) of one connection in the chunk before: each
  // offset the start of a message record of that connection.
  void IndexData(const Fields& fields, const Reader& at, Reader data) {
    if (FieldValue<uint32_t>(fields, "ver", at) != 1) at.Fail("index data version is not 1");
    const uint32_t conn = FieldValue<uint32_t>(fields, "conn", at);
    const uint32_t count = FieldValue<uint32_t>(fields, "count", at);
    if (uint64_t{count} * 12 != data.left()) at.Fail("index data count x 12 bytes differs from its data length");
    if (!current_) at.Fail("index data record without its chunk before it");
    for (uint32_t i = 0; i < count; ++i) {
      data.Take(8, "index entry time");
      const uint32_t offset = data.U32("index entry offset");
      const auto m = current_->messages.find(offset);
      if (m == current_->messages.end() || m->second != conn)
        data.Fail("index entry offset " + std::to_string(offset) + " is not a message of connection " +
                  std::to_string(conn) + " in its chunk");
    }
    if (current_->index.count(conn)) at.Fail("two index data records of one connection after a chunk");
    current_->index[conn] = count;
  }

  void ChunkInfo(const Fields& fields, const Reader& at, Reader data) {
    if (FieldValue<uint32_t>(fields, "ver", at) != 1) at.Fail("chunk info version is not 1");
    const uint64_t chunk_pos = FieldValue<uint64_t>(fields, "chunk_pos", at);
    FieldValue<uint64_t>(fields, "start_time", at);
    FieldValue<uint64_t>(fields, "end_time", at);
    const uint32_t count = FieldValue<uint32_t>(fields, "count", at);
    if (uint64_t{count} * 8 != data.left()) at.Fail("chunk info count x 8 bytes differs from its data length");
    std::map<uint32_t, uint32_t> counts;
    for (uint32_t i = 0; i < count; ++i) {
      const uint32_t conn = data.U32("chunk info connection");
      if (counts.count(conn)) data.Fail("a connection counted twice in a chunk info");
      counts[conn] = data.U32("chunk info count");
    }
    chunk_infos_.emplace_back(chunk_pos, std::move(counts));
  }

  void Chunk(const Fields& fields, const Reader& at, const Reader& data) {
    const std::string& compression = Field(fields, "compression", 0, at);
    const uint32_t size = FieldValue<uint32_t>(fields, "size", at);
    if (size > kMaxChunkBytes)
      at.Fail("chunk of " + std::to_string(size) + " bytes (calica reads chunks up to " + std::to_string(kMaxChunkBytes) +
              ")");
    Reader raw = data;
    const uint64_t origin = raw.offset();
    const uint8_t* in = raw.Take(raw.left(), "chunk data");
    const size_t in_size = data.left();
    if (compression == "none") {
      if (size != in_size) at.Fail("uncompressed chunk size differs from its data length");
      chunk_origin_ = origin;
      Records(Reader(in, in_size, path_, origin), true);
      return;
    }
    std::string out;
    if (compression == "bz2") Bunzip(in, in_size, size, at, &out);
    else if (compression == "lz4") Unlz4(in, in_size, size, at, &out);
    else at.Fail("chunk compression '" + compression + "' (none, bz2, lz4)");
    if (out.size() != size) at.Fail("chunk decompresses to " + std::to_string(out.size()) + " bytes, not " + std::to_string(size));
    chunk_origin_ = origin;
    Records(Reader(reinterpret_cast<const uint8_t*>(out.data()), out.size(), path_, origin), true);
  }

  // Streams into `out`, which grows with the output; stops beyond `size`.
  void Bunzip(const uint8_t* in, size_t in_size, uint32_t size, const Reader& at, std::string* out) {
    bz_stream s{};
    if (BZ2_bzDecompressInit(&s, 0, 0) != BZ_OK) at.Fail("cannot start bz2 decompression");
    s.next_in = const_cast<char*>(reinterpret_cast<const char*>(in));
    s.avail_in = static_cast<unsigned>(in_size);
    char buf[65536];
    int rc = BZ_OK;
    while (rc == BZ_OK) {
      s.next_out = buf;
      s.avail_out = sizeof(buf);
      rc = BZ2_bzDecompress(&s);
      out->append(buf, sizeof(buf) - s.avail_out);
      if (out->size() > size) break;
      if (rc == BZ_OK && s.avail_in == 0 && s.avail_out != 0) break;  // input ends before the stream
    }
    BZ2_bzDecompressEnd(&s);
    if (rc != BZ_STREAM_END && out->size() <= size) at.Fail("bz2 chunk data is corrupt or short");
  }

  void Unlz4(const uint8_t* in, size_t in_size, uint32_t size, const Reader& at, std::string* out) {
    if (in_size > static_cast<size_t>(INT32_MAX)) at.Fail("lz4 chunk data beyond 2 GiB");
    roslz4_stream s{};
    s.input_next = const_cast<char*>(reinterpret_cast<const char*>(in));
    s.input_left = static_cast<int>(in_size);
    if (roslz4_decompressStart(&s) != ROSLZ4_OK) at.Fail("cannot start lz4 decompression");
    char buf[65536];
    int rc = ROSLZ4_OK;
    while (rc == ROSLZ4_OK) {
      s.output_next = buf;
      s.output_left = sizeof(buf);
      rc = roslz4_decompress(&s);
      out->append(buf, sizeof(buf) - s.output_left);
      if (out->size() > size) break;
      if (rc == ROSLZ4_OK && s.input_left == 0 && s.output_left != 0) break;
    }
    roslz4_decompressEnd(&s);
    if (rc != ROSLZ4_STREAM_END && out->size() <= size) at.Fail("lz4 chunk data is corrupt or short");
  }

  const std::string& path_;
  std::map<uint32_t, std::string> types_;  // connection id -> "type md5sum"
  struct ChunkRecords {
    std::map<uint64_t, uint32_t> messages;  // record offset in the uncompressed chunk -> connection
    std::map<uint32_t, uint32_t> index;     // connection -> entries of its index record after the chunk
  };
  std::map<uint64_t, ChunkRecords> chunks_;  // by file offset of the chunk record
  ChunkRecords* current_ = nullptr;          // the chunk the next index records belong to
  uint64_t chunk_origin_ = 0;                // file offset of the current chunk's data
  std::set<uint64_t> top_records_;           // file offsets of the top-level records
  uint64_t index_pos_ = 0;
  std::vector<std::pair<uint64_t, std::map<uint32_t, uint32_t>>> chunk_infos_;  // chunk_pos, counts
};

// A read-only mapping of a whole file.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) throw InputError(path, "", "not a regular file");
    size_ = static_cast<size_t>(st.st_size);
    if (size_ == 0) return;
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p == MAP_FAILED) throw InputError(path, "", std::string("cannot map: ") + std::strerror(errno));
    data_ = static_cast<const uint8_t*>(p);
  }
  ~MappedFile() {
    if (data_) ::munmap(const_cast<uint8_t*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  int fd_ = -1;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace

void CheckBagBounds(const std::string& path) {
  const MappedFile file(path);
  const size_t magic = sizeof(kMagic) - 1;
  if (file.size() < magic || std::memcmp(file.data(), kMagic, magic) != 0)
    throw InputError(path, "", "not a ROS 1 bag (no \"#ROSBAG V2.0\" line; calica reads bag format 2.0)");
  BagWalker walker(path);
  const Reader records(file.data() + magic, file.size() - magic, path, magic);
  walker.Records(records, false);
  walker.CheckIndex(Reader(file.data(), magic, path, 0));
}

}  // namespace calica
