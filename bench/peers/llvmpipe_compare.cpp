// Side-by-side timing of tegel's raster backend and Mesa's llvmpipe (through OSMesa) on the
// same meshes, cameras and lighting at 1920x1080 with 2 threads (LP_NUM_THREADS=2 and
// --threads 2), printing both figures and the ratio from one run.
//
// Scenes: a 1,310,720-triangle icosphere (subdivision 8; the same scene as bench_raster's
// icosphere8) and scenes/bunny.json (the bunny and its floor quad). llvmpipe draws every
// mesh from one static VBO with back-face culling and a per-pixel Blinn-Phong fragment
// shader implementing tegel's lighting model (docs/scene-format.md) (ambient + Lambert + Blinn-Phong over the
// scene's lights, two-sided normal, no shadows); tegel renders the same scene with
// --shading phong (shadows, which the z-buffer cannot do, are dropped in both). Depth-only:
// llvmpipe with colour writes masked and an empty fragment shader; tegel with
// RasterConfig::depthOnly. Each figure is the median (and the minimum) of `frames` frames
// after one warm-up, llvmpipe and tegel frames interleaved so that other load on a shared
// machine falls on both alike; llvmpipe frames end with glFinish. The depth-only passes are
// printed next to the Masked Occlusion Culling figures that issue 3 quotes, as quotes: they
// were measured on another machine (a Sapphire Rapids one), and MOC is not packaged for
// Debian, so it is neither built nor run here and no ratio is formed with them.
//
// Both renderers must draw the same thing, or the timings compare different work; the
// program exits 1 when they do not: on every case the coverage (llvmpipe depth < 1 against
// tegel's finite depth) may differ on at most kMaxCoverageOff of the pixels (edge pixels),
// and the Blinn-Phong images must agree to kMinPsnr (llvmpipe's colour buffer is 8-bit
// linear RGBA, its fastest format, so dark tones are quantised: the PSNR is bounded by
// that, about 50 dB here, not by disagreement).
//
// Usage: bench_llvmpipe_compare [frames=20]
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include "bench/icosphere_scene.h"
#include "core/camera.h"
#include "core/image_io.h"
#include "core/image_metrics.h"
#include "core/render.h"
#include "core/shading.h"
#include "raster/raster_backend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

using namespace tegel;
using Clock = std::chrono::steady_clock;

using tegel::bench::kIcosphereScene;  // bench/icosphere_scene.h, also bench_raster's

constexpr int kW = 1920, kH = 1080;

const char* kVertexShader = R"(#version 130
in vec3 pos;
in vec3 nrm;
uniform mat4 mvp;
out vec3 wp;
out vec3 wn;
void main() { wp = pos; wn = nrm; gl_Position = mvp * vec4(pos, 1.0); })";

// tegel's lighting: c = kd (ca + sum cl max(0, n.l)) + sum ks cl max(0, n.h)^p, n.l > 0
const char* kFragmentShader = R"(#version 130
in vec3 wp;
in vec3 wn;
uniform vec3 eye, kd, ks;
uniform float shin, amb;
uniform int nl;
uniform vec4 lpos[4];  // w = 1: point light position; w = 0: unit direction toward the light
uniform vec3 lcol[4];
out vec4 frag;
void main() {
  vec3 n = normalize(wn);
  vec3 e = normalize(eye - wp);
  if (dot(n, e) < 0.0) n = -n;
  vec3 c = kd * amb;
  for (int i = 0; i < nl; ++i) {
    vec3 l = lpos[i].w > 0.5 ? normalize(lpos[i].xyz - wp) : lpos[i].xyz;
    float ndl = dot(n, l);
    if (ndl > 0.0) {
      vec3 h = normalize(e + l);
      c += lcol[i] * (kd * ndl + ks * pow(max(0.0, dot(n, h)), shin));
    }
  }
  frag = vec4(c, 1.0);
})";

const char* kDepthFragmentShader = R"(#version 130
void main() {})";

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    std::fprintf(stderr, "shader: %s\n", log);
    std::exit(1);
  }
  return s;
}

GLuint program(const char* fs) {
  const GLuint p = glCreateProgram();
  glAttachShader(p, compile(GL_VERTEX_SHADER, kVertexShader));
  glAttachShader(p, compile(GL_FRAGMENT_SHADER, fs));
  glBindAttribLocation(p, 0, "pos");
  glBindAttribLocation(p, 1, "nrm");
  glLinkProgram(p);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    std::fprintf(stderr, "link failed\n");
    std::exit(1);
  }
  return p;
}

struct GlMesh {
  GLuint vbo = 0, ibo = 0;
  GLsizei count = 0;
  uint32_t material = 0;
};

constexpr double kMinPsnr = 40.0;          // dB, Blinn-Phong cases
constexpr double kMaxCoverageOff = 0.001;  // fraction of pixels covered in one renderer only

struct Result {
  double glMs = 0, tegelMs = 0, glMin = 0, tegelMin = 0;
  double psnr = 0;         // Blinn-Phong cases (0 for depth-only)
  double coverageOff = 0;  // fraction of pixels covered by one renderer only
};

Result compare(const Scene& scene, bool depthOnly, int frames, int threads = 2, bool gl = true) {
  const CameraFrame cam = CameraFrame::make(scene.camera, kW, kH);
  // --- llvmpipe ---
  std::vector<GlMesh> meshes;
  for (const Mesh& m : scene.meshes) {
    std::vector<float> v;
    for (size_t i = 0; i < m.positions.size(); ++i) {
      for (int k = 0; k < 3; ++k) v.push_back(float(m.positions[i][k]));
      for (int k = 0; k < 3; ++k) v.push_back(float(m.normals[i][k]));
    }
    std::vector<uint32_t> idx;
    for (const auto& t : m.indices) idx.insert(idx.end(), t.begin(), t.end());
    GlMesh g;
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(v.size() * 4), v.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &g.ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(idx.size() * 4), idx.data(), GL_STATIC_DRAW);
    g.count = GLsizei(idx.size());
    g.material = m.material;
    meshes.push_back(g);
  }
  const GLuint prog = program(depthOnly ? kDepthFragmentShader : kFragmentShader);
  glUseProgram(prog);
  // projection: OpenGL perspective, near/far bracketing the scene
  const double n = 0.01, f = 100.0, t = cam.tanHalfY;
  glm::dmat4 proj(0.0);
  proj[0][0] = 1.0 / (t * cam.aspect);
  proj[1][1] = 1.0 / t;
  proj[2][2] = -(f + n) / (f - n);
  proj[2][3] = -1.0;
  proj[3][2] = -2.0 * f * n / (f - n);
  const glm::mat4 mvp = glm::mat4(proj * cam.viewMatrix());
  glUniformMatrix4fv(glGetUniformLocation(prog, "mvp"), 1, GL_FALSE, &mvp[0][0]);
  if (!depthOnly) {
    const ShadingSetup setup = ShadingSetup::make(scene, SpecularModel::Blinn, MathMode::Exact, Vec3(0));
    std::vector<float> lpos, lcol;
    for (const ShadingLight& l : setup.lights) {
      const Vec3 p = l.point ? l.position : l.toLight;
      lpos.insert(lpos.end(), {float(p.x), float(p.y), float(p.z), l.point ? 1.f : 0.f});
      lcol.insert(lcol.end(), {float(l.color.x), float(l.color.y), float(l.color.z)});
    }
    glUniform3f(glGetUniformLocation(prog, "eye"), float(cam.eye.x), float(cam.eye.y), float(cam.eye.z));
    glUniform1i(glGetUniformLocation(prog, "nl"), GLint(setup.lights.size()));
    glUniform4fv(glGetUniformLocation(prog, "lpos"), GLsizei(setup.lights.size()), lpos.data());
    glUniform3fv(glGetUniformLocation(prog, "lcol"), GLsizei(setup.lights.size()), lcol.data());
  }
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glColorMask(!depthOnly, !depthOnly, !depthOnly, !depthOnly);
  const Vec3 bg = scene.image.background;
  glClearColor(float(bg.x), float(bg.y), float(bg.z), 1.f);
  glViewport(0, 0, kW, kH);
  auto drawFrame = [&] {
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    for (const GlMesh& g : meshes) {
      if (!depthOnly) {
        const Material& m = scene.materials[g.material];
        const double ca = m.ambient.value_or(scene.ambient);
        glUniform3f(glGetUniformLocation(prog, "kd"), float(m.diffuse.x), float(m.diffuse.y), float(m.diffuse.z));
        glUniform3f(glGetUniformLocation(prog, "ks"), float(m.specular.x), float(m.specular.y), float(m.specular.z));
        glUniform1f(glGetUniformLocation(prog, "shin"), float(m.shininess));
        glUniform1f(glGetUniformLocation(prog, "amb"), float(ca));
      }
      glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
      glEnableVertexAttribArray(0);
      glEnableVertexAttribArray(1);
      glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 24, nullptr);
      glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 24, reinterpret_cast<void*>(12));
      glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr);
    }
    glFinish();
  };
  // --- tegel ---
  RenderOptions opt = optionsFromScene(scene);
  opt.backend = "raster";
  opt.width = kW;
  opt.height = kH;
  opt.threads = threads;
  opt.spp = 1;
  opt.shading = ShadingModel::Phong;
  opt.shadingForced = true;
  opt.specular = SpecularModel::Blinn;
  opt.cull = CullMode::On;
  RasterConfig cfg;
  cfg.depthOnly = depthOnly;
  Renderer renderer(scene, opt, createRasterBackend(cfg));
  Framebuffer fb;
  RenderStats stats;
  // one warm-up frame each, then the frames interleaved (llvmpipe, tegel, llvmpipe, ...) so
  // that load from other processes on a shared machine falls on both alike
  drawFrame();
  renderer.renderFrame(scene.camera, fb, stats);
  std::vector<double> glTimes, tegelTimes;
  for (int i = 0; i < frames; ++i) {
    auto a = Clock::now();
    if (gl) {
      drawFrame();
      glTimes.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
    }
    a = Clock::now();
    renderer.renderFrame(scene.camera, fb, stats);
    tegelTimes.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  Image glImg;
  std::vector<float> glDepth;
  if (gl) {
    glDepth.resize(size_t(kW) * kH);
    glReadPixels(0, 0, kW, kH, GL_DEPTH_COMPONENT, GL_FLOAT, glDepth.data());
  }
  if (gl && !depthOnly) {
    std::vector<float> px(size_t(kW) * kH * 4);
    glReadPixels(0, 0, kW, kH, GL_RGBA, GL_FLOAT, px.data());
    glImg.width = kW;
    glImg.height = kH;
    glImg.rgb.resize(size_t(kW) * kH * 3);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        for (int k = 0; k < 3; ++k) glImg.at(x, y)[k] = px[(size_t(kH - 1 - y) * kW + x) * 4 + k];
  }
  for (const GlMesh& g : meshes) {
    glDeleteBuffers(1, &g.vbo);
    glDeleteBuffers(1, &g.ibo);
  }
  glDeleteProgram(prog);

  Result r;
  r.glMs = gl ? median(glTimes) : 0;
  r.tegelMs = median(tegelTimes);
  r.glMin = gl ? *std::min_element(glTimes.begin(), glTimes.end()) : 0;
  r.tegelMin = *std::min_element(tegelTimes.begin(), tegelTimes.end());
  r.psnr = depthOnly || !gl ? 0 : computeSimpleMetrics(glImg, toImage(fb)).psnr;
  if (gl) {
    size_t off = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const bool glCovered = glDepth[size_t(kH - 1 - y) * kW + x] < 1.0f;
        const bool tegelCovered = std::isfinite(fb.depth[size_t(y) * kW + x]);
        off += glCovered != tegelCovered ? 1 : 0;
      }
    r.coverageOff = double(off) / (double(kW) * kH);
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage = "usage: bench_llvmpipe_compare [frames]   (frames per case, 1..1000, default 20)\n";
  int frames = 20;
  if (argc > 2) {
    std::fprintf(stderr, "bench_llvmpipe_compare: too many arguments\n%s", usage);
    return 2;
  }
  if (argc == 2) {
    if (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
      std::fputs(usage, stdout);
      return 0;
    }
    char* end = nullptr;
    const long n = std::strtol(argv[1], &end, 10);
    if (*end != '\0' || n < 1 || n > 1000) {
      std::fprintf(stderr, "bench_llvmpipe_compare: frames must be an integer in [1, 1000], not '%s'\n%s", argv[1], usage);
      return 2;
    }
    frames = int(n);
  }
  setenv("LP_NUM_THREADS", "2", 1);  // before the driver starts its rasterizer threads
  OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!ctx) {
    std::fprintf(stderr, "OSMesaCreateContextExt failed\n");
    return 1;
  }
  // 8-bit RGBA colour buffer: llvmpipe's fastest path (tegel writes float RGB)
  std::vector<uint8_t> buffer(size_t(kW) * kH * 4);
  if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, kW, kH)) {
    std::fprintf(stderr, "OSMesaMakeCurrent failed\n");
    return 1;
  }
  std::printf("renderer: %s (%s), LP_NUM_THREADS=2; tegel raster --threads 2 (%s); %d frames, median\n",
              reinterpret_cast<const char*>(glGetString(GL_RENDERER)),
              reinterpret_cast<const char*>(glGetString(GL_VERSION)), currentSimdTarget().c_str(), frames);
  const Scene ico = loadSceneFromString(kIcosphereScene, "icosphere8.json");
  const Scene bunny = loadScene(TEGEL_SOURCE_DIR "/scenes/bunny.json");
  std::printf("%-28s %10s %10s %8s %9s %9s   %s\n", "case (1920x1080)", "llvmpipe", "tegel", "ratio", "PSNR",
              "cov. off", "(min llvmpipe / min tegel / ratio of minima)");
  std::vector<std::string> failures;
  for (const auto& [name, scene] : {std::pair<const char*, const Scene*>{"icosphere8 (1.31M tris)", &ico},
                                    std::pair<const char*, const Scene*>{"bunny (69k tris + floor)", &bunny}}) {
    for (const bool depthOnly : {false, true}) {
      const Result r = compare(*scene, depthOnly, frames);
      char psnr[32];
      if (depthOnly) std::snprintf(psnr, sizeof psnr, "%7s", "-");
      else std::snprintf(psnr, sizeof psnr, "%7.1f dB", r.psnr);
      std::printf("%-20s %-7s %8.2f ms %7.2f ms %7.2fx %9s %8.4f%%   (%.2f / %.2f / %.2fx)\n", name,
                  depthOnly ? "depth" : "phong", r.glMs, r.tegelMs, r.glMs / r.tegelMs, psnr, 100 * r.coverageOff,
                  r.glMin, r.tegelMin, r.glMin / r.tegelMin);
      std::fflush(stdout);
      const std::string what = std::string(name) + (depthOnly ? " depth" : " phong");
      char msg[200];
      if (!depthOnly && !(r.psnr >= kMinPsnr)) {
        std::snprintf(msg, sizeof msg, "%s: PSNR %.1f dB, below %.0f dB", what.c_str(), r.psnr, kMinPsnr);
        failures.push_back(msg);
      }
      if (!(r.coverageOff <= kMaxCoverageOff)) {
        std::snprintf(msg, sizeof msg, "%s: %.4f%% of the pixels covered by one renderer only (at most %.2f%%)",
                      what.c_str(), 100 * r.coverageOff, 100 * kMaxCoverageOff);
        failures.push_back(msg);
      }
    }
  }
  // Intel's Masked Occlusion Culling is not packaged for Debian, so it is not built here. Its
  // figures, quoted in issue 3, were measured on a Sapphire Rapids machine, not this one:
  // they are printed as quotes, and tegel's depth-only pass on this machine on its own line,
  // with no ratio between figures from different machines.
  const Result ico2 = compare(ico, true, frames, 2, false);
  const Result bunny1 = compare(bunny, true, frames, 1, false);
  std::printf("\nMasked Occlusion Culling (precise coverage), quoted from issue 3: measured on a Sapphire Rapids\n"
              "machine, not this one, and not built or run here, so no ratio is formed\n");
  std::printf("%-28s %14s %22s\n", "case (1920x1080)", "MOC (quoted)", "tegel depth (here)");
  std::printf("%-28s %11s    %10.2f ms (min %.2f)\n", "icosphere8 depth, 2 threads", "about 15 ms", ico2.tegelMs,
              ico2.tegelMin);
  std::printf("%-28s %11s    %10.2f ms (min %.2f)\n", "bunny depth, 1 thread", "about 1.4 ms", bunny1.tegelMs,
              bunny1.tegelMin);
  if (!failures.empty()) {
    OSMesaDestroyContext(ctx);
    for (const std::string& f : failures) std::fprintf(stderr, "bench_llvmpipe_compare: %s\n", f.c_str());
    std::fprintf(stderr, "bench_llvmpipe_compare: the two renderers do not draw the same picture, so the timings compare different work\n");
    return 1;
  }
  OSMesaDestroyContext(ctx);
  return 0;
}
