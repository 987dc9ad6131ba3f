// Side-by-side timing of tegel's ray backend and POV-Ray 3.7 (Debian's `povray`) on the same
// Whitted-style scenes, printing both figures and the ratio from one run.
//
// Each tegel scene is written out as POV-Ray scene description (writePov below): the same
// camera (POV-Ray's left-handed camera made right-handed with a negative `right` vector),
// background, lights (point: no attenuation; directional: `parallel`; where no light casts
// shadows, every object is `no_shadow`; where only some do, the others are `shadowless`,
// which in POV-Ray also drops their highlights), analytic spheres, triangle meshes as
// `mesh2` (vertex normals for Phong/Gouraud materials, none for flat ones or where a vertex
// has none; POV-Ray has no Gouraud shading), and per material: pigment (colour or a
// checker of the same cells), `ambient` (scene or material value, with ambient_light 1),
// `diffuse 1` (Lambert), `specular ks roughness 1/p` (POV-Ray's Blinn-Phong; `phong` when the
// scene asks for the reflection-vector model), `reflection` (kr; with transmit kt:
// `reflection { kr, kr + kt fresnel on }`), transmit kt with `interior { ior }`.
// `max_trace_level` is max_depth + 1 (POV-Ray counts the camera ray as level 1) and
// `adc_bailout` 1/256, tegel's minimum ray weight. Both render one sample per pixel centre
// (POV-Ray: -A) at the same size with the same number of threads (+WTn, --threads n).
//
// What the figures compare: POV-Ray's "Trace Time" (its own timer, rendering only; parse
// and bounding-box build reported apart) against tegel's renderFrame (rendering only; its
// BVH build is in prepare), each the median of `reps` runs, interleaved so that other load
// on a shared machine falls on both alike. POV-Ray is a separate process per run; its
// startup is outside the trace timer. Where tegel's lighting model (docs/scene-format.md)
// differs from POV-Ray's defaults, the translation follows tegel's: shadows of
// transmissive objects are opaque in tegel, so such an object is `no_shadow` in POV-Ray
// and an opaque, slightly smaller twin that is `no_image no_reflection` casts its shadow;
// and `conserve_energy`
// makes POV-Ray transmit kt (1 - F) as tegel does. The images of both tegel backends (ray
// and reference) are compared with POV-Ray's by PSNR: below 40 dB on a scene the
// translation can match, the program exits 1. Where it cannot match, it names why
// (tegel's flat and Gouraud shading light each triangle at its centroid or vertices,
// unshadowed, where POV-Ray lights every pixel; a `shadowless` light drops highlights).
// The images are kept with --out DIR (and after a failure).
//
// Usage: bench_povray_compare [--reps N] [--width W] [--height H] [--threads T] [--out DIR] [scene.json ...]
//        (defaults: 5 reps, 1920x1080, 2 threads, scenes/whitted.json and scenes/cornell.json)
#include "core/backend.h"
#include "core/files.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/shading.h"
#include "raytrace/ray_backend.h"
#include "raytrace/reference_backend.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace tegel;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Both backends must be within this of POV-Ray's image on every scene the translation can
// match, or the timings compare different pictures.
constexpr double kMinPsnr = 40.0;

std::string vec(const Vec3& v) {
  char b[128];
  std::snprintf(b, sizeof b, "<%.9g, %.9g, %.9g>", v.x, v.y, v.z);
  return b;
}

std::string rgb(const Vec3& c) { return "rgb " + vec(c); }

// The finish and pigment of material m (see the header comment).
// checkerH: more than the scene's largest |y| (see the checker below); extra: object modifiers.
std::string texture(const Scene& sc, const RenderOptions& opt, const Material& m, double checkerH,
                    const std::string& extra) {
  std::ostringstream s;
  s.precision(9);
  s << "texture { pigment { ";
  if (m.checker) {
    // tegel: cell floor(x/scale) + floor(z/scale), even -> a. POV-Ray's checker adds
    // floor(y) as well: stretched in y to twice the scene's height and shifted by half of
    // it, floor(y) is 0 everywhere in the scene (cells are the same on walls and spheres)
    s << "checker " << rgb(m.checker->a) << " " << rgb(m.checker->b) << " scale <" << m.checker->scale << ", "
      << 2.0 * checkerH << ", " << m.checker->scale << "> translate <0, " << -checkerH << ", 0>";
  } else {
    s << "color rgbt <" << m.diffuse.x << ", " << m.diffuse.y << ", " << m.diffuse.z << ", " << m.transmit << ">";
  }
  s << " } finish { ambient " << m.ambient.value_or(sc.ambient) << " diffuse 1 brilliance 1";
  const double ks = (m.specular.x + m.specular.y + m.specular.z) / 3.0;
  if (ks > 0) {
    if (opt.specular == SpecularModel::Blinn) s << " specular " << ks << " roughness " << 1.0 / std::max(m.shininess, 1e-4);
    else s << " phong " << ks << " phong_size " << m.shininess;
  }
  // conserve_energy: POV-Ray then transmits kt (1 - F) beside the reflected kr + kt F, as
  // tegel does; without it the transmitted kt is added whole (a brighter glass)
  if (m.transmit > 0)
    s << " reflection { " << m.reflect << ", " << m.reflect + m.transmit << " fresnel on } conserve_energy";
  else if (m.reflect > 0) s << " reflection { " << m.reflect << " }";
  s << " } }";
  if (m.transmit > 0) s << " interior { ior " << m.ior << " }";
  s << extra;
  return s.str();
}

// POV-Ray scene description of a tegel scene at the options' size and depth.
std::string writePov(const Scene& sc, const RenderOptions& opt) {
  std::ostringstream s;
  s.precision(9);
  s << "#version 3.7;\n";
  s << "global_settings { max_trace_level " << opt.maxDepth + 1 << " adc_bailout " << opt.minWeight
    << " ambient_light rgb 1 assumed_gamma 1.0 }\n";
  const double aspect = double(opt.width) / opt.height;
  const double hfov = 2.0 * std::atan(std::tan(sc.camera.fovY * M_PI / 360.0) * aspect) * 180.0 / M_PI;
  // right-handed: a negative right vector mirrors POV-Ray's left-handed image
  s << "camera { perspective location " << vec(sc.camera.eye) << " sky " << vec(sc.camera.up) << " up y right -x*"
    << aspect << " angle " << hfov << " look_at " << vec(sc.camera.target) << " }\n";
  s << "background { " << rgb(sc.image.background) << " }\n";
  const auto [lo, hi] = sc.bounds();
  const Vec3 centre = lo.x <= hi.x ? 0.5 * (lo + hi) : Vec3(0.0);
  const double far = lo.x <= hi.x ? 1e3 * std::max(1.0, glm::length(hi - lo)) : 1e3;
  const double checkerH = 1.0 + (lo.y <= hi.y ? std::max(std::abs(lo.y), std::abs(hi.y)) : 0.0);
  // A `shadowless` POV-Ray light also loses its highlights. When no light casts shadows,
  // the lights stay ordinary and every object gets `no_shadow` instead; when only some do,
  // the others are `shadowless` (the one difference left, printed by main).
  bool anyShadows = false;
  for (const Light& l : sc.lights) anyShadows |= l.shadows;
  const std::string objectExtra = anyShadows ? "" : " no_shadow";
  for (const Light& l : sc.lights) {
    if (l.type == Light::Type::Point) {
      s << "light_source { " << vec(l.position) << " " << rgb(l.color);
    } else {
      const Vec3 d = glm::normalize(l.direction);
      s << "light_source { " << vec(centre - far * d) << " " << rgb(l.color) << " parallel point_at " << vec(centre);
    }
    if (!l.shadows && anyShadows) s << " shadowless";
    s << " }\n";
  }
  // Shadows of transmissive objects are opaque in tegel (docs/scene-format.md); POV-Ray
  // lets light through them. Such an object is `no_shadow`, and an opaque twin that only casts
  // shadows (`no_image no_reflection`: not seen directly, through refraction or in
  // mirrors) stands in for it, shrunk by kTwinShrink so that it never meets the shadow
  // rays leaving the object's own lit surface (the rays leaving its inner surface, as
  // tegel's do, still meet it).
  constexpr double kTwinShrink = 1e-4;
  auto twin = [&](const Material& mat) { return anyShadows && mat.transmit > 0; };
  for (const Sphere& sp : sc.spheres) {
    const Material& mat = sc.materials[sp.material];
    s << "sphere { " << vec(sp.center) << ", " << sp.radius << " "
      << texture(sc, opt, mat, checkerH, objectExtra + (twin(mat) ? " no_shadow" : "")) << " }\n";
    if (twin(mat))
      s << "sphere { " << vec(sp.center) << ", " << sp.radius * (1.0 - kTwinShrink)
        << " pigment { rgb 0 } no_image no_reflection }\n";
  }
  for (size_t mi = 0; mi < sc.meshes.size(); ++mi) {
    const Mesh& m = sc.meshes[mi];
    const Material& mat = sc.materials[m.material];
    const ShadingModel model = opt.shadingForced ? opt.shading : mat.shading.value_or(opt.shading);
    // vertex normals, unless the material is flat or some vertex has none (tegel then uses
    // the face normal there; POV-Ray's mesh2 has no such fallback, so the mesh goes flat)
    bool smooth = model != ShadingModel::Flat && m.normals.size() == m.positions.size();
    for (size_t i = 0; smooth && i < m.normals.size(); ++i) smooth = glm::length(m.normals[i]) > 0;
    const bool tw = twin(mat);
    if (tw) s << "#declare TegelMesh" << mi << " = ";
    s << "mesh2 {\n  vertex_vectors { " << m.positions.size();
    for (const Vec3& p : m.positions) s << ",\n    " << vec(p);
    s << " }\n";
    if (smooth) {
      s << "  normal_vectors { " << m.normals.size();
      for (const Vec3& n : m.normals) s << ",\n    " << vec(n);
      s << " }\n";
    }
    s << "  face_indices { " << m.indices.size();
    for (const auto& t : m.indices) s << ",\n    <" << t[0] << ", " << t[1] << ", " << t[2] << ">";
    if (!tw) {
      s << " }\n  " << texture(sc, opt, mat, checkerH, objectExtra) << "\n}\n";
      continue;
    }
    Vec3 lo(1e300), hi(-1e300);
    for (const Vec3& p : m.positions) {
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
    const Vec3 c = 0.5 * (lo + hi);
    s << " }\n}\n";
    s << "object { TegelMesh" << mi << " " << texture(sc, opt, mat, checkerH, objectExtra + " no_shadow") << " }\n";
    s << "object { TegelMesh" << mi << " pigment { rgb 0 } no_image no_reflection translate " << vec(-c) << " scale "
      << 1.0 - kTwinShrink << " translate " << vec(c) << " }\n";
  }
  return s.str();
}

// The seconds in a POV-Ray statistics line such as "  Trace Time:  0 hours  0 minutes
// 0 seconds (0.588 seconds)"; -1 when the line is missing.
double povSeconds(const std::string& log, const std::string& label) {
  const std::regex re(label + R"(:[^(\n]*\(([0-9.]+) seconds\))");
  std::smatch m;
  return std::regex_search(log, m, re) ? std::stod(m[1]) : -1.0;
}

// A count in a POV-Ray statistics line ("Rays:  3603784", "Shadow Ray Tests:  2372841").
double povCount(const std::string& log, const std::string& label) {
  const std::regex re(label + R"(:\s+([0-9]+))");
  std::smatch m;
  return std::regex_search(log, m, re) ? std::stod(m[1]) : 0.0;
}

struct PovRun {
  double parse = 0, bounding = 0, trace = 0, rays = 0, shadowTests = 0;
};

// Runs POV-Ray on dir/name.pov in dir (no shell: the arguments go to it as they are),
// writing dir/name.png and its output to dir/name.log; throws std::runtime_error with the
// end of the log on failure.
PovRun runPov(const fs::path& dir, const std::string& name, const RenderOptions& opt) {
  const fs::path log = dir / (name + ".log");
  // +FN: PNG; -A: one sample per pixel centre; -D: no display; -V: no progress lines
  std::vector<std::string> args = {TEGEL_POVRAY, "+I" + name + ".pov", "+O" + name + ".png", "+FN",
                                   "+W" + std::to_string(opt.width), "+H" + std::to_string(opt.height), "-A",
                                   "+WT" + std::to_string(opt.threads), "-D", "-V"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // posix_spawn, not fork: glibc spawns with a shared address space, so the parent's pages
  // are not marked copy-on-write (with fork, tegel's next frame took twice as long, faulting
  // on every framebuffer page it wrote)
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::fflush(stdout);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (err != 0) throw std::runtime_error(std::string("cannot run " TEGEL_POVRAY ": ") + std::strerror(err));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::string text;
  try {
    text = readTextFile(log);
  } catch (const InputError&) {  // no log: the child could not start
  }
  PovRun r;
  r.trace = povSeconds(text, "Trace Time");
  const bool exited = WIFEXITED(status);
  if (!exited || WEXITSTATUS(status) != 0 || r.trace < 0) {
    std::string how = exited ? "exit status " + std::to_string(WEXITSTATUS(status))
                             : (WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status)) : "unknown status");
    throw std::runtime_error("POV-Ray failed (" + how + ") on " + (dir / (name + ".pov")).string() + ":\n" +
                             text.substr(text.size() > 4000 ? text.size() - 4000 : 0));
  }
  r.parse = povSeconds(text, "Parse Time");
  r.bounding = povSeconds(text, "Bounding Time");
  r.rays = povCount(text, "Rays");
  r.shadowTests = povCount(text, "Shadow Ray Tests");
  return r;
}

// A file name for scene number i: its stem with anything but letters, digits, '-' and '_'
// replaced, after the number (two scenes may share a stem).
std::string fileName(size_t i, const fs::path& scene) {
  std::string stem = scene.stem().string();
  for (char& ch : stem)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') ch = '_';
  return std::to_string(i) + "_" + stem;
}

// Why the POV-Ray translation of a scene cannot draw the same picture (empty: it can).
std::vector<std::string> cannotMatch(const Scene& sc, const RenderOptions& opt) {
  std::vector<std::string> why;
  bool anyShadows = false, allShadows = true;
  for (const Light& l : sc.lights) {
    anyShadows |= l.shadows;
    allShadows &= l.shadows;
  }
  bool specular = false;
  for (const Material& m : sc.materials) specular |= m.specular.x > 0 || m.specular.y > 0 || m.specular.z > 0;
  if (anyShadows && !allShadows && specular)
    why.push_back("its unshadowed lights are `shadowless` in POV-Ray, which drops their highlights");
  // tegel lights a flat triangle once, at its centroid, and a Gouraud triangle at its
  // vertices, both unshadowed; POV-Ray lights every pixel (with the face normal, or the
  // interpolated one: it has no Gouraud shading)
  bool flat = false, gouraud = false;
  std::string flatName, gouraudName;
  for (const Mesh& m : sc.meshes) {
    const Material& mat = sc.materials[m.material];
    const ShadingModel model = opt.shadingForced ? opt.shading : mat.shading.value_or(opt.shading);
    if (model == ShadingModel::Flat && !flat) flat = true, flatName = mat.name;
    if (model == ShadingModel::Gouraud && !gouraud) gouraud = true, gouraudName = mat.name;
  }
  if (flat)
    why.push_back("material '" + flatName + "' is flat-shaded: tegel lights each triangle once at its centroid, "
                  "unshadowed, POV-Ray every pixel");
  if (gouraud)
    why.push_back("material '" + gouraudName + "' is Gouraud-shaded, which POV-Ray has not (it draws the mesh with "
                  "interpolated normals, as Phong)");
  return why;
}

// Renders every scene with both and prints one line each; 2 on a bad scene file, 1 when a
// scene that the translation can match is below kMinPsnr from POV-Ray (ray or reference
// backend), 0 otherwise (failures throw).
int compareScenes(const std::vector<fs::path>& scenes, const fs::path& dir, int reps, int width, int height,
                  int threads) {
  bool failures = false;
  for (const fs::path& file : scenes) {
    Scene sc;
    try {
      sc = loadScene(file);
    } catch (const InputError& e) {
      std::fprintf(stderr, "bench_povray_compare: %s\n", e.what());
      return 2;  // bad input
    }
    RenderOptions opt = optionsFromScene(sc);
    opt.backend = "ray";
    opt.width = width;
    opt.height = height;
    opt.threads = threads;
    const std::string name = fileName(&file - scenes.data(), file);
    const std::vector<std::string> reasons = cannotMatch(sc, opt);
    for (const std::string& r : reasons) std::printf("(%s: %s)\n", name.c_str(), r.c_str());
    {
      std::ofstream pov(dir / (name + ".pov"));
      pov << writePov(sc, opt);
      if (!pov) throw std::runtime_error("cannot write " + (dir / (name + ".pov")).string());
    }
    const auto t0 = Clock::now();
    Renderer renderer(sc, opt, createRayBackend());
    const double prepare = std::chrono::duration<double>(Clock::now() - t0).count();
    Framebuffer fb;
    RenderStats stats;
    renderer.renderFrame(sc.camera, fb, stats);  // warm-up (allocations, first touch)
    runPov(dir, name, opt);                      // warm-up (page cache, binary)
    std::vector<double> povT, tegelT;
    PovRun last;
    for (int r = 0; r < reps; ++r) {
      last = runPov(dir, name, opt);
      povT.push_back(last.trace);
      const auto f0 = Clock::now();
      renderer.renderFrame(sc.camera, fb, stats);
      tegelT.push_back(std::chrono::duration<double>(Clock::now() - f0).count());
    }
    writeImage(dir / (name + "_tegel.png"), fb);
    // the reference backend, the second side of the check: POV-Ray and the reference agree
    // where the converted scene matches, so a ray-backend-only error shows as a gap
    // between the two PSNRs
    RenderOptions refOpt = opt;
    refOpt.backend = "reference";
    Framebuffer refFb;
    {
      Renderer ref(sc, refOpt, createReferenceBackend());
      RenderStats refStats;
      ref.renderFrame(sc.camera, refFb, refStats);
    }
    writeImage(dir / (name + "_reference.png"), refFb);
    const Image povImg = readImage(dir / (name + ".png"));
    const double psnr = computeSimpleMetrics(povImg, toImage(fb), name).psnr;
    const double psnrRef = computeSimpleMetrics(povImg, toImage(refFb), name).psnr;
    const double pm = median(povT), tm = median(tegelT);
    std::printf("%-14s %9.1f ms %9.1f ms %7.2fx %6.1f dB %6.1f dB   (%.1f ms / %.1f ms; rays %.2fM + %.2fM / %.2fM)\n",
                name.c_str(), 1e3 * pm, 1e3 * tm, pm / tm, psnr, psnrRef, 1e3 * (last.parse + last.bounding),
                1e3 * prepare, 1e-6 * last.rays, 1e-6 * last.shadowTests, 1e-6 * double(stats.counters.rays()));
    std::fflush(stdout);
    for (const auto& [who, p] : {std::pair<const char*, double>{"ray backend", psnr}, {"reference backend", psnrRef}}) {
      if (p >= kMinPsnr) continue;
      if (reasons.empty()) {
        std::fprintf(stderr, "bench_povray_compare: %s: the %s is %.1f dB from POV-Ray, below %.0f dB (images in %s)\n",
                     file.c_str(), who, p, kMinPsnr, dir.c_str());
        failures = true;
      } else {
        std::printf("(%s: the %s is %.1f dB from POV-Ray, below %.0f dB: the converted scene cannot match, see above)\n",
                    name.c_str(), who, p, kMinPsnr);
      }
    }
  }
  return failures ? 1 : 0;
}

int usageError(const std::string& msg, const char* usage) {
  std::fprintf(stderr, "bench_povray_compare: %s\n%s", msg.c_str(), usage);
  return 2;
}

bool parseInt(const char* s, int lo, int hi, int& out) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v < lo || v > hi) return false;
  out = int(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage =
      "usage: bench_povray_compare [--reps N] [--width W] [--height H] [--threads T] [--out DIR] [scene.json ...]\n"
      "  defaults: 5 reps, 1920x1080, 2 threads, scenes/whitted.json scenes/cornell.json\n";
  int reps = 5, width = 1920, height = 1080, threads = 2;
  std::string outDir;
  std::vector<fs::path> scenes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    const bool takesValue = a == "--reps" || a == "--width" || a == "--height" || a == "--threads" || a == "--out";
    if (takesValue && i + 1 >= argc) return usageError(a + " needs a value", usage);
    if (a == "--reps") {
      if (!parseInt(argv[++i], 1, 1000, reps)) return usageError("--reps must be an integer in [1, 1000]", usage);
    } else if (a == "--width") {
      if (!parseInt(argv[++i], 1, 16384, width)) return usageError("--width must be an integer in [1, 16384]", usage);
    } else if (a == "--height") {
      if (!parseInt(argv[++i], 1, 16384, height)) return usageError("--height must be an integer in [1, 16384]", usage);
    } else if (a == "--threads") {
      if (!parseInt(argv[++i], 1, 1024, threads)) return usageError("--threads must be an integer in [1, 1024]", usage);
    } else if (a == "--out") {
      outDir = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return usageError("unknown option " + a, usage);
    } else {
      scenes.emplace_back(a);
    }
  }
  if (scenes.empty()) scenes = {fs::path(TEGEL_SOURCE_DIR) / "scenes/whitted.json", fs::path(TEGEL_SOURCE_DIR) / "scenes/cornell.json"};

  fs::path dir;
  bool removeDir = false;
  std::error_code ec;
  if (outDir.empty()) {
    char tmpl[] = "/tmp/tegel-povray-XXXXXX";
    if (!mkdtemp(tmpl)) {
      std::perror("bench_povray_compare: mkdtemp");
      return 1;
    }
    dir = tmpl;
    removeDir = true;
  } else {
    dir = fs::absolute(outDir);
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) return usageError("--out: cannot create folder " + dir.string(), usage);
  }

  std::printf("tegel ray backend (--threads %d, %s) vs %s (+WT%d, -A), %dx%d, median of %d interleaved runs\n",
              threads, currentSimdTarget().c_str(), TEGEL_POVRAY, threads, width, height, reps);
  std::printf("%-14s %12s %12s %8s %9s %9s   %s\n", "scene", "POV-Ray", "tegel", "ratio", "PSNR", "ref PSNR",
              "(POV-Ray parse + bounding / tegel prepare; rays: POV-Ray rays + shadow tests / tegel)");
  int rc = 1;
  try {
    rc = compareScenes(scenes, dir, reps, width, height, threads);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_povray_compare: %s\n", e.what());
    rc = 1;
  }
  // a failure keeps the temporary folder: its images show the disagreement
  if (removeDir && rc != 1) fs::remove_all(dir, ec);
  else if (rc != 2) std::printf("images, logs and .pov files in %s\n", dir.c_str());
  return rc;
}
