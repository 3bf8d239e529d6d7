#include "fuzz/fuzz_input.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace calica::fuzz {

namespace fs = std::filesystem;

namespace {

void RemoveInputDir() {
  std::error_code ec;
  fs::remove_all(InputDir(), ec);
}

}  // namespace

const std::string& InputDir() {
  // Never destroyed: the exit handler below still needs it.
  static const std::string& dir = *new std::string([] {
    std::error_code ec;
    fs::path root = "/dev/shm";
    if (!fs::is_directory(root, ec)) {
      const char* tmp = std::getenv("TMPDIR");
      root = tmp && *tmp ? tmp : "/tmp";
    }
    const fs::path d = root / ("calica-fuzz-" + std::to_string(getpid()));
    fs::create_directories(d, ec);
    CALICA_CHECK(!ec);
    std::atexit(RemoveInputDir);
    return d.string();
  }());
  return dir;
}

std::string WriteInput(const uint8_t* data, size_t size, const std::string& file_name) {
  const std::string path = InputDir() + "/" + file_name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  CALICA_CHECK(f != nullptr);
  CALICA_CHECK(size == 0 || std::fwrite(data, 1, size, f) == size);
  CALICA_CHECK(std::fclose(f) == 0);
  return path;
}

}  // namespace calica::fuzz
