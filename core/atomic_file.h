// Atomic output files (DESIGN.md "Errors": never a half-written output).
//
// Every writer in core/ writes to a temporary file beside the target (same
// folder, so the final rename stays on one file system) and renames it over
// the target only once the write has succeeded. Failures throw InputError
// naming the target path; the temporary file is removed.
#pragma once

#include <functional>
#include <string>

namespace calica {

// A temporary path beside `path` that keeps its extension (libraries such as
// OpenCV pick the encoder from it): "dir/.name.tmp-<pid>-<n>.ext".
std::string TemporaryPathFor(const std::string& path);

// Calls write(tmp_path), then renames tmp_path to `path`. If `write` throws or
// the rename fails, the temporary file is removed and InputError(path) is
// thrown (an exception thrown by `write` is rethrown unchanged).
void WriteAtomically(const std::string& path, const std::function<void(const std::string& tmp_path)>& write);

// Writes `bytes` to `path` atomically.
void WriteFileAtomically(const std::string& path, const std::string& bytes);

// The whole file as bytes; InputError "PATH: cannot open WHAT" (`what`:
// "scene description", ...; empty: "for reading") if it cannot be opened,
// "PATH: is a directory, expected a file" for a folder.
std::string ReadFileBytes(const std::string& path, const std::string& what = "");

}  // namespace calica
