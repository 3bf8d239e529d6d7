// Scene description YAML: ParseSceneDescription (LoadSceneDescription = file
// bytes + ParseSceneDescription). Documented round trip: ResolvedYaml of a
// parsed description parses back to the same description (`calica sim`
// writes it as scene.yaml).
#include "fuzz/fuzz_input.h"
#include "scenes/description.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace calica;
  const std::string text(reinterpret_cast<const char*>(data), size);
  SceneDescription d;
  if (!fuzz::Expect([&] { d = ParseSceneDescription(text, "scene.yaml"); })) return 0;
  const std::string resolved = ResolvedYaml(d);
  CALICA_CHECK(ResolvedYaml(ParseSceneDescription(resolved, "scene.yaml (resolved)")) == resolved);
  return 0;
}
