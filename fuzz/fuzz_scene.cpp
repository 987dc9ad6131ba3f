// Scene loader: JSON text to Scene. Any input ends in a Scene or an InputError; a crash,
// leak, UBSan report, hang or an allocation past libFuzzer's limit is a finding. Mesh files
// the text names are read relative to the scratch folder (fuzz_util.h).
#include "core/scene.h"
#include "fuzz_util.h"

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path file = tegel::fuzz::scratchDir() / "fuzz.json";
  try {
    const tegel::Scene s = tegel::loadSceneFromString(std::string(reinterpret_cast<const char*>(data), size), file);
    (void)s.triangleCount();
  } catch (const tegel::InputError&) {
  }
  return 0;
}
