// A bounds check of an OpenEXR file's headers before OpenEXR reads them.
#pragma once

#include <string>

namespace calica {

// Walks a single-part scan-line EXR file at `path` (magic, version flags;
// the header: name\0 type\0 int32 size, value[size] ..., a \0; the line
// offset table, one uint64 per chunk; each chunk: int32 y, int32 size, data)
// and throws InputError(path, "", "not a readable EXR file: ... (byte N)")
// unless every name and type is a terminated string of <= 31 (255 with long
// names) bytes, every attribute (a fixed-size type with its exact size), the
// offset table and every chunk fit in the file, and the header has a dataWindow and a known compression. Tiled,
// deep and multi-part files are refused (calica writes none).
//
// Why: OpenEXR 3.1 allocates (and, under ASan, fills) the size an attribute
// or a chunk declares before it reads it, so a file of a few hundred bytes
// costs it seconds and up to 2 GB (found by fuzz/fuzz_exr). This check reads
// the header, the offset table and 8 bytes per chunk.
void CheckExrHeaderBounds(const std::string& path);

}  // namespace calica
