// Eric Haines' Neutral File Format (NFF, the SPD's format; docs/scene-format.md "NFF"), for
// untrusted files: one pass over the tokens, every count checked against the tokens left
// before anything is reserved, every number finite, every error "<file>:<line>: <what>".
//
// Mapping: v -> the camera (from, at, up; angle is the full vertical field of view; resolution
// the image size; hither ignored), b -> the background, l -> a point light (without a colour:
// white of intensity 1/sqrt(number of lights), SPD's rule for renderers that do not scale
// lights themselves), f -> a material (diffuse = Kd * colour, specular = Ks, shininess =
// Shine, reflect = Ks, transmit = T, ior), s -> an analytic sphere, p -> a polygon (fan
// triangles when convex, ear clipping when concave: gears' faces have concavities), pp -> a
// polygon with vertex normals, c -> an open cone or cylinder tessellated with 24 sides.
#include "geometry.h"
#include "scene_import.h"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace tegel {
namespace {

constexpr int kConeSides = 24;
constexpr size_t kMaxPolygonVertices = 1u << 16;  // more is not a polygon, it is a mistake
constexpr size_t kMaxEarClipVertices = 512;       // concave polygons above this: fan, warned
constexpr int kMaxLights = 32;                    // = kMaxLights (core/shading.h)
constexpr int kMaxResolution = 16384;

struct Token {
  std::string_view text;
  uint32_t line;
};

class NffReader {
 public:
  NffReader(std::string_view text, const std::string& name, uint64_t maxTriangles)
      : text_(text), name_(name), maxTriangles_(maxTriangles) {}

  ImportedFile read() {
    tokenize();
    out_.format = SceneFormat::Nff;
    while (pos_ < toks_.size()) entity();
    flushMesh();
    if (out_.parts.empty() && out_.spheres.empty()) failAt(lastLine(), "the file has no objects (s, p, pp, c)");
    // lights without a colour share the SPD's intensity rule
    const double uncoloured = lights_.empty() ? 1.0 : 1.0 / std::sqrt(double(lights_.size()));
    for (auto& [l, coloured] : lights_) {
      if (!coloured) l.color = Vec3(uncoloured);
      out_.lights.push_back(l);
    }
    if (concaveFanned_ > 0)
      out_.warnings.push_back(name_ + ": " + std::to_string(concaveFanned_) + " concave polygons of more than " +
                              std::to_string(kMaxEarClipVertices) + " vertices were fan-triangulated (may be wrong)");
    if (insideOnly_ > 0)
      out_.warnings.push_back(name_ + ": " + std::to_string(insideOnly_) +
                              " objects with negative radii (inside only) are rendered from both sides");
    out_.sourceMeshes = out_.parts.size();
    return std::move(out_);
  }

 private:
  [[noreturn]] void failAt(uint32_t line, const std::string& what) const {
    throw InputError(name_ + ":" + std::to_string(line) + ": " + what);
  }
  uint32_t lastLine() const { return toks_.empty() ? 1 : toks_.back().line; }

  void tokenize() {
    uint32_t line = 1;
    size_t i = 0;
    const size_t n = text_.size();
    while (i < n) {
      const char c = text_[i];
      if (c == '\n') {
        ++line, ++i;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++i;
      } else if (c == '#') {
        while (i < n && text_[i] != '\n') ++i;
      } else {
        const size_t s = i;
        while (i < n && !(text_[i] == ' ' || text_[i] == '\t' || text_[i] == '\r' || text_[i] == '\n' ||
                          text_[i] == '\f' || text_[i] == '\v' || text_[i] == '#'))
          ++i;
        toks_.push_back({text_.substr(s, i - s), line});
      }
    }
  }

  const Token& next(const char* what) {
    if (pos_ >= toks_.size()) failAt(lastLine(), std::string("the file ends early: expected ") + what);
    return toks_[pos_++];
  }
  double number(const char* what) {
    const Token& t = next(what);
    double v = 0;
    const char* b = t.text.data();
    const char* e = b + t.text.size();
    if (b != e && *b == '+') ++b;  // from_chars takes no '+'
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e)
      failAt(t.line, "'" + std::string(t.text.substr(0, 40)) + "' is not a number (" + what + ")");
    if (!std::isfinite(v)) failAt(t.line, std::string("a number is not finite (") + what + ")");
    return v;
  }
  Vec3 vec3(const char* what) {
    const double x = number(what), y = number(what), z = number(what);
    return {x, y, z};
  }
  int64_t count(const char* what, int64_t lo, int64_t hi, uint32_t& line) {
    const Token& t = next(what);
    line = t.line;
    int64_t v = 0;
    const auto r = std::from_chars(t.text.data(), t.text.data() + t.text.size(), v);
    if (r.ec != std::errc() || r.ptr != t.text.data() + t.text.size())
      failAt(t.line, "'" + std::string(t.text.substr(0, 40)) + "' is not an integer (" + what + ")");
    if (v < lo || v > hi)
      failAt(t.line, std::string(what) + " " + std::to_string(v) + " is outside " + std::to_string(lo) + ".." +
                         std::to_string(hi));
    return v;
  }

  void entity() {
    const Token& t = toks_[pos_++];
    const std::string_view k = t.text;
    if (k == "v") return view(t.line);
    if (k == "b") {
      const Vec3 c = vec3("b: background colour");
      checkColour(c, t.line, "b");
      out_.background = c;
      return;
    }
    if (k == "l") return light(t.line);
    if (k == "f") return fill(t.line);
    if (k == "s") return sphere(t.line);
    if (k == "p") return polygon(t.line, false);
    if (k == "pp") return polygon(t.line, true);
    if (k == "c") return cone(t.line);
    failAt(t.line, "unknown entity '" + std::string(k.substr(0, 40)) + "' (NFF has v, b, l, f, c, s, p, pp and # comments)");
  }

  void checkColour(const Vec3& c, uint32_t line, const char* what) const {
    for (int i = 0; i < 3; ++i)
      if (c[i] < 0 || c[i] > 1e6) failAt(line, std::string(what) + ": colour components must be in 0..1e6");
  }

  void view(uint32_t line) {
    if (haveView_) failAt(line, "a second 'v' (viewpoint) entity");
    haveView_ = true;
    NamedCamera cam;
    cam.name = "v";
    bool from = false, at = false, up = false, angle = false;
    while (pos_ < toks_.size()) {
      const Token& t = toks_[pos_];
      if (t.text == "from") ++pos_, cam.camera.eye = vec3("from"), from = true;
      else if (t.text == "at") ++pos_, cam.camera.target = vec3("at"), at = true;
      else if (t.text == "up") ++pos_, cam.camera.up = vec3("up"), up = true;
      else if (t.text == "angle") {
        ++pos_;
        const double a = number("angle");
        if (!(a > 0 && a < 180)) failAt(t.line, "angle must be in (0, 180) degrees");
        cam.camera.fovY = a, angle = true;
      } else if (t.text == "hither") ++pos_, number("hither");  // no near plane in tegel
      else if (t.text == "resolution") {
        ++pos_;
        uint32_t l = 0;
        const int w = int(count("resolution x", 1, kMaxResolution, l));
        const int h = int(count("resolution y", 1, kMaxResolution, l));
        out_.resolution = {w, h};
      } else break;
    }
    if (!from || !at || !up || !angle)
      failAt(line, "the 'v' entity needs from, at, up and angle (missing:" + std::string(from ? "" : " from") +
                       (at ? "" : " at") + (up ? "" : " up") + (angle ? "" : " angle") + ")");
    const Vec3 d = cam.camera.target - cam.camera.eye;
    if (glm::length(d) == 0) failAt(line, "'at' must differ from 'from'");
    if (glm::length(cam.camera.up) == 0 || glm::length(glm::cross(glm::normalize(d), glm::normalize(cam.camera.up))) < 1e-9)
      failAt(line, "'up' must be non-zero and not parallel to the view direction");
    out_.cameras.push_back(cam);
  }

  void light(uint32_t line) {
    if (lights_.size() >= size_t(kMaxLights))
      failAt(line, "more than " + std::to_string(kMaxLights) + " lights (tegel's limit)");
    Light l;
    l.type = Light::Type::Point;
    l.position = vec3("l: light position");
    bool coloured = false;
    // an optional colour: three more numbers on the same line
    if (pos_ + 2 < toks_.size() && toks_[pos_].line == line && toks_[pos_ + 1].line == line &&
        toks_[pos_ + 2].line == line) {
      l.color = vec3("l: light colour");
      checkColour(l.color, line, "l");
      coloured = true;
    }
    lights_.push_back({l, coloured});
  }

  void fill(uint32_t line) {
    Material m;
    const Vec3 rgb = vec3("f: colour");
    checkColour(rgb, line, "f");
    const double kd = number("f: Kd"), ks = number("f: Ks"), shine = number("f: Shine"), t = number("f: T"),
                 ior = number("f: index of refraction");
    if (kd < 0 || ks < 0 || shine < 0 || t < 0) failAt(line, "f: Kd, Ks, Shine and T must be >= 0");
    if (t > 0 && !(ior > 0)) failAt(line, "f: a transmitting material needs an index of refraction > 0");
    m.diffuse = rgb * kd;
    m.specular = Vec3(std::min(ks, 1e6));
    m.shininess = std::min(shine, 1e6);
    m.reflect = std::min(ks, 1.0);
    m.transmit = std::min(t, 1.0);
    m.ior = ior > 0 ? ior : 1.0;
    // consecutive identical fills (SPD writes one per object) are one material
    for (size_t i = 0; i < out_.materials.size(); ++i) {
      const Material& o = out_.materials[i];
      if (o.diffuse == m.diffuse && o.specular == m.specular && o.shininess == m.shininess && o.reflect == m.reflect &&
          o.transmit == m.transmit && o.ior == m.ior) {
        setMaterial(uint32_t(i));
        return;
      }
    }
    if (out_.materials.size() >= 65536) failAt(line, "more than 65536 distinct materials");
    m.name = "nff" + std::to_string(out_.materials.size());
    out_.materials.push_back(m);
    setMaterial(uint32_t(out_.materials.size() - 1));
  }
  void setMaterial(uint32_t i) {
    if (haveMaterial_ && i == material_) return;
    flushMesh();
    material_ = i;
    haveMaterial_ = true;
  }
  uint32_t currentMaterial() {
    if (!haveMaterial_) {  // objects before any 'f': tegel's default grey
      Material m;
      m.name = "nff_default";
      out_.materials.push_back(m);
      material_ = uint32_t(out_.materials.size() - 1);
      haveMaterial_ = true;
    }
    return material_;
  }

  void addTriangles(uint64_t n, uint32_t line) {
    triangles_ += n;
    if (triangles_ > maxTriangles_) failAt(line, "more than " + std::to_string(maxTriangles_) + " triangles");
  }

  void sphere(uint32_t line) {
    Sphere s;
    s.center = vec3("s: centre");
    double r = number("s: radius");
    if (r == 0) failAt(line, "s: the radius must not be 0");
    if (r < 0) ++insideOnly_, r = -r;
    s.radius = r;
    s.material = currentMaterial();
    // a sphere takes the rasterizer's icosphere at level 4 (320 triangles): bounded like triangles
    addTriangles(320, line);
    s.name = "s at line " + std::to_string(line);
    out_.spheres.push_back(s);
  }

  Mesh& mesh() {
    const uint32_t m = currentMaterial();
    if (!open_) {
      cur_ = Mesh{};
      cur_.material = m;
      cur_.name = "nff part " + std::to_string(out_.parts.size());
      open_ = true;
    }
    return cur_;
  }
  void flushMesh() {
    if (open_ && !cur_.indices.empty()) out_.parts.push_back(std::move(cur_));
    open_ = false;
  }

  void polygon(uint32_t line, bool normals) {
    uint32_t l = 0;
    const size_t per = normals ? 6 : 3;
    const int64_t n = count(normals ? "pp: vertex count" : "p: vertex count", 3, int64_t(kMaxPolygonVertices), l);
    if (uint64_t(n) * per > toks_.size() - pos_)
      failAt(line, "the polygon declares " + std::to_string(n) + " vertices, more than the rest of the file holds");
    addTriangles(uint64_t(n - 2), line);
    std::vector<Vec3> p(static_cast<size_t>(n)), nv;
    if (normals) nv.resize(size_t(n));
    for (int64_t i = 0; i < n; ++i) {
      p[i] = vec3("polygon vertex");
      if (normals) nv[i] = vec3("polygon vertex normal");
    }
    // the plane's normal (Newell's method: robust for concave polygons)
    Vec3 nn(0);
    for (int64_t i = 0; i < n; ++i) {
      const Vec3 &a = p[i], &b = p[(i + 1) % n];
      nn += Vec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    const double len = glm::length(nn);
    if (!(len > 0) || !std::isfinite(len)) {
      ++degenerate_;
      return;  // zero area: nothing to draw
    }
    nn /= len;
    std::vector<std::array<uint32_t, 3>> tris;
    triangulate(p, nn, tris);
    Mesh& m = mesh();
    if (m.positions.size() + p.size() > uint64_t(UINT32_MAX)) failAt(line, "more than 2^32 - 1 vertices in one part");
    const uint32_t base = uint32_t(m.positions.size());
    for (size_t i = 0; i < p.size(); ++i) {
      m.positions.push_back(p[i]);
      if (normals) {
        const double nl = glm::length(nv[i]);
        m.normals.push_back(nl > 0 && std::isfinite(nl) ? nv[i] / nl : nn);
      } else {
        m.normals.push_back(nn);
      }
    }
    for (const auto& t : tris) m.indices.push_back({base + t[0], base + t[1], base + t[2]});
  }

  // Triangles of a planar polygon wound counter-clockwise about `n`: a fan when it is convex,
  // ear clipping otherwise (a concave polygon's fan crosses its outline).
  void triangulate(const std::vector<Vec3>& p, const Vec3& n, std::vector<std::array<uint32_t, 3>>& out) {
    const size_t k = p.size();
    // project onto the plane's dominant axes, oriented so that the polygon is counter-clockwise
    int ax = 0;
    if (std::abs(n.y) > std::abs(n[ax])) ax = 1;
    if (std::abs(n.z) > std::abs(n[ax])) ax = 2;
    const int u = (ax + 1) % 3, v = (ax + 2) % 3;
    const double sgn = n[ax] >= 0 ? 1.0 : -1.0;
    std::vector<glm::dvec2> q(k);
    for (size_t i = 0; i < k; ++i) q[i] = {p[i][u], sgn * p[i][v]};
    auto cross = [&](size_t a, size_t b, size_t c) {
      return (q[b].x - q[a].x) * (q[c].y - q[a].y) - (q[b].y - q[a].y) * (q[c].x - q[a].x);
    };
    bool convex = true;
    for (size_t i = 0; i < k && convex; ++i) convex = cross(i, (i + 1) % k, (i + 2) % k) >= 0;
    if (convex || k > kMaxEarClipVertices) {
      if (!convex) ++concaveFanned_;
      for (size_t i = 1; i + 1 < k; ++i) out.push_back({0, uint32_t(i), uint32_t(i + 1)});
      return;
    }
    std::vector<uint32_t> ring(k);
    for (size_t i = 0; i < k; ++i) ring[i] = uint32_t(i);
    auto inside = [&](size_t a, size_t b, size_t c, size_t x) {
      const double d1 = cross(a, b, x), d2 = cross(b, c, x), d3 = cross(c, a, x);
      return d1 >= 0 && d2 >= 0 && d3 >= 0;
    };
    size_t guard = 0, i = 0;
    while (ring.size() > 3 && guard < 2 * ring.size() + 2) {
      const size_t m = ring.size();
      const size_t a = ring[(i + m - 1) % m], b = ring[i % m], c = ring[(i + 1) % m];
      bool ear = cross(a, b, c) > 0;
      for (size_t j = 0; ear && j < m; ++j) {
        const size_t x = ring[j];
        if (x == a || x == b || x == c) continue;
        if (q[x] == q[a] || q[x] == q[b] || q[x] == q[c]) continue;
        ear = !inside(a, b, c, x);
      }
      if (ear) {
        out.push_back({uint32_t(a), uint32_t(b), uint32_t(c)});
        ring.erase(ring.begin() + std::ptrdiff_t(i % m));
        guard = 0;
        if (i >= ring.size()) i = 0;
      } else {
        i = (i + 1) % m;
        ++guard;
      }
    }
    // what is left (three vertices, or a self-intersecting rest): a fan
    for (size_t j = 1; j + 1 < ring.size(); ++j) out.push_back({ring[0], ring[j], ring[j + 1]});
  }

  void cone(uint32_t line) {
    const Vec3 b = vec3("c: base");
    double r0 = number("c: base radius");
    const Vec3 a = vec3("c: apex");
    double r1 = number("c: apex radius");
    if ((r0 < 0) != (r1 < 0) && r0 != 0 && r1 != 0) failAt(line, "c: the radii must have the same sign");
    const bool inside = r0 < 0 || r1 < 0;
    if (inside) ++insideOnly_, r0 = std::abs(r0), r1 = std::abs(r1);
    const Vec3 axis = a - b;
    const double len = glm::length(axis);
    if (!(len > 0)) failAt(line, "c: the base and apex must differ");
    if (r0 == 0 && r1 == 0) failAt(line, "c: both radii are 0");
    addTriangles(2 * kConeSides, line);
    const Vec3 w = axis / len;
    const Vec3 helper = std::abs(w.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    const Vec3 uu = glm::normalize(glm::cross(w, helper)), vv = glm::cross(w, uu);
    Mesh& m = mesh();
    const uint32_t base = uint32_t(m.positions.size());
    for (int i = 0; i <= kConeSides; ++i) {
      const double t = 2 * 3.14159265358979323846 * (i % kConeSides) / kConeSides;
      const Vec3 d = std::cos(t) * uu + std::sin(t) * vv;
      const Vec3 nrm = glm::normalize(len * d - (r1 - r0) * w);
      m.positions.push_back(b + r0 * d);
      m.positions.push_back(a + r1 * d);
      m.normals.push_back(inside ? -nrm : nrm);
      m.normals.push_back(inside ? -nrm : nrm);
    }
    // (uu, vv, w) is right-handed, so the angle grows counter-clockwise seen from the apex's side:
    // base_i, base_i+1, apex_i+1 faces outward
    for (int i = 0; i < kConeSides; ++i) {
      const uint32_t b0 = base + 2 * i, a0 = b0 + 1, b1 = b0 + 2, a1 = b0 + 3;
      if (r0 > 0) inside ? m.indices.push_back({b0, a1, b1}) : m.indices.push_back({b0, b1, a1});
      if (r1 > 0) inside ? m.indices.push_back({b0, a0, a1}) : m.indices.push_back({b0, a1, a0});
    }
  }

  std::string_view text_;
  std::string name_;
  uint64_t maxTriangles_;
  std::vector<Token> toks_;
  size_t pos_ = 0;
  ImportedFile out_;
  std::vector<std::pair<Light, bool>> lights_;
  bool haveView_ = false, haveMaterial_ = false, open_ = false;
  uint32_t material_ = 0;
  Mesh cur_;
  uint64_t triangles_ = 0;
  size_t concaveFanned_ = 0, insideOnly_ = 0, degenerate_ = 0;
};

}  // namespace

ImportedFile readNff(std::string_view text, const std::string& name, uint64_t maxTriangles) {
  return NffReader(text, name, maxTriangles).read();
}

}  // namespace tegel
