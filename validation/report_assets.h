// Files embedded into calica_validation at build time (validation/CMakeLists.txt,
// validation/embed_file.cmake): the vendored uPlot library (assets/js/uplot/,
// MIT, see assets/js/README.md) and the report page's own script and style.
// Embedding rather than reading assets/ at run time keeps report.html
// self-contained whatever folder the binary runs from.
#pragma once

#include <cstddef>
#include <string_view>

namespace calica::embedded {

extern const unsigned char kUplotJs[];
extern const std::size_t kUplotJsSize;
extern const unsigned char kUplotCss[];
extern const std::size_t kUplotCssSize;
extern const unsigned char kUplotLicense[];
extern const std::size_t kUplotLicenseSize;
extern const unsigned char kReportPageJs[];
extern const std::size_t kReportPageJsSize;
extern const unsigned char kReportPageCss[];
extern const std::size_t kReportPageCssSize;

inline std::string_view View(const unsigned char* bytes, std::size_t size) {
  return std::string_view(reinterpret_cast<const char*>(bytes), size);
}

}  // namespace calica::embedded
