// A ROS 1 bag checked against its own size before rosbag reads it.
//
// rosbag_storage sizes its buffers from the file's words (record header and
// data lengths, a chunk's uncompressed size) and roscpp_serialization sizes a
// message's arrays from their length prefixes, both before they check that
// the bytes exist; a 30 kB file can ask for gigabytes. CheckBagBounds walks
// the bag format 2.0 (wiki.ros.org/Bags/Format/2.0) itself:
//  - the "#ROSBAG V2.0\n" line, then records of header_len, header fields
//    (field_len, "name=value"), data_len, data, each within what remains;
//  - the fields rosbag reads, each of its exact size (op 1 byte, conn 4,
//    time 8, index_pos 8 within the file, ...), and known ops only;
//  - chunks: compression none (size == data_len), bz2 or lz4, decompressed
//    here by streaming into a buffer that grows with the real output, which
//    must equal the declared size and stay within kMaxChunkBytes; the records
//    inside are walked the same way;
//  - the index rosbag follows: index_pos at a record; index data records
//    (count x 12 bytes) after their chunk, each entry's offset the start of a
//    message record of its connection in that chunk; chunk infos (count x 8
//    bytes) whose chunk_pos is a chunk and whose counts are exactly those of
//    the index records after it; one type and md5sum per connection id;
//  - every message of the types calica decodes (sensor_msgs/Image,
//    CompressedImage, CameraInfo, PointCloud2, tf2_msgs/TFMessage,
//    std_msgs/String) walked field by field against its connection's type:
//    every string and array length within the message, no trailing bytes.
// Anything else is an InputError naming the file and the byte offset.
#pragma once

#include <cstddef>
#include <string>

namespace calica {

// The largest uncompressed chunk calica reads (a chunk holds at least one
// message; a 16384 x 16384 RGBA image is 1 GiB, calica's images are at most
// 16384 px a side, and rosbag writes 768 kB chunks by default).
inline constexpr size_t kMaxChunkBytes = size_t{1} << 30;

void CheckBagBounds(const std::string& path);

}  // namespace calica
