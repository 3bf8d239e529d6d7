#include <embree3/rtcore.h>

namespace calica {
// The Embree version this build links (for `calica info` / bench headers).
const char* EmbreeVersionString() { return RTC_VERSION_STRING; }
}  // namespace calica
