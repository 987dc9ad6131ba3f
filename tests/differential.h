// Seeded random scenes for differential testing of the fast backends against the reference
// (tests/test_differential.cpp, scripts/differential_long.sh). One seed gives one scene, the
// same on every machine (std::mt19937_64 and explicit arithmetic only; no distributions whose
// output the standard leaves to the library).
//
// A scene: a few objects of every type (sphere, icosphere, box, quad, triangles, a mesh file)
// with transforms, at a scale from 1e-4 to 1e6, offset from the origin by up to 1e7, mostly
// standing on a checkered floor of 1e1 to 1e6 times their size, wound either way; point and
// directional lights with and without shadows; mirrors and glass with ior 1.0 to 2.5;
// checker textures; spp 1 or 4; Phong or Blinn; flat, Gouraud or Phong shading (globally
// and per material); cameras outside the objects, within the scene's bounds, and inside a
// closed object.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>

namespace tegel::testing {

class SceneRng {
 public:
  explicit SceneRng(uint64_t seed) : g_(seed * 0x9E3779B97F4A7C15ull + 12345) {}
  double u() { return double(g_() >> 11) * 0x1.0p-53; }      // [0, 1)
  double u(double a, double b) { return a + (b - a) * u(); }
  int i(int a, int b) { return a + int(g_() % uint64_t(b - a + 1)); }  // [a, b]
  bool p(double prob) { return u() < prob; }
  double log10u(double a, double b) { return std::pow(10.0, u(a, b)); }

 private:
  std::mt19937_64 g_;
};

struct DifferentialOptions {
  int width = 64, height = 40;
  std::filesystem::path octahedron;  // tests/meshes/octahedron.obj
  std::filesystem::path teapot;      // tests/meshes/teapot.obj
};

inline nlohmann::json vec(double x, double y, double z) { return nlohmann::json::array({x, y, z}); }

inline nlohmann::json randomScene(uint64_t seed, const DifferentialOptions& o) {
  using nlohmann::json;
  SceneRng r(seed);
  const double S = r.log10u(-4, 6);                                   // object size
  const double off = r.p(0.4) ? 0.0 : r.log10u(0, 7);                // distance from the origin
  const double ox = off * r.u(-1, 1), oy = off * r.u(-1, 1), oz = off * r.u(-1, 1);
  const bool floor = r.p(0.7);
  json s;
  s["version"] = 1;
  s["image"] = {{"width", o.width}, {"height", o.height},
                {"background", vec(r.u(0, 0.6), r.u(0, 0.7), r.u(0.2, 1))}};
  s["ambient"] = r.p(0.3) ? 0.0 : r.u(0, 0.25);
  const char* shadings[] = {"flat", "gouraud", "phong"};
  s["render"] = {{"backend", "ray"}, {"shading", shadings[r.i(0, 2)]},
                 {"specular", r.p(0.5) ? "phong" : "blinn"}, {"max_depth", r.i(0, 4)},
                 {"spp", r.p(0.25) ? 4 : 1}};
  json materials = json::object();
  auto material = [&](const std::string& name, bool glassy) {
    json m;
    if (r.p(0.35)) m["diffuse"] = {{"checker", {{"a", vec(r.u(), r.u(), r.u())}, {"b", vec(r.u(), r.u(), r.u())},
                                                {"scale", S * r.log10u(-0.7, 0.5)}}}};
    else m["diffuse"] = vec(r.u(0.05, 1), r.u(0.05, 1), r.u(0.05, 1));
    m["specular"] = r.p(0.3) ? 0.0 : r.u(0, 1);
    m["shininess"] = r.log10u(0, 2.5);
    if (r.p(0.3)) m["reflect"] = r.u(0.2, 0.9);
    if (glassy && r.p(0.3)) {
      m["transmit"] = r.u(0.5, 1.0);
      m["ior"] = r.u(1.0, 2.5);
      if (r.p(0.5)) m["diffuse"] = vec(0, 0, 0);
    }
    if (r.p(0.3)) m["ambient"] = r.u(0, 0.3);
    if (r.p(0.25)) m["shading"] = shadings[r.i(0, 2)];
    materials[name] = m;
    return name;
  };
  json objects = json::array();
  if (floor) {
    const double F = S * r.log10u(1, 6);
    json q = {{"type", "quad"}, {"material", material("floor", false)}};
    json c = json::array({vec(ox - F, oy, oz - F), vec(ox + F, oy, oz - F), vec(ox + F, oy, oz + F),
                          vec(ox - F, oy, oz + F)});
    if (r.p(0.5)) c = json::array({c[3], c[2], c[1], c[0]});  // the other winding
    q["corners"] = c;
    objects.push_back(q);
  }
  // objects around (ox, oy + S, oz), above the floor
  const int n = r.i(1, 4);
  double cx = 0, cy = 0, cz = 0;
  int closedIndex = -1;  // an object whose inside the camera may look from
  json closedCentre;
  for (int k = 0; k < n; ++k) {
    const double px = ox + S * r.u(-2, 2), py = oy + S * r.u(0.8, 2.5), pz = oz + S * r.u(-2, 2);
    cx += px / n, cy += py / n, cz += pz / n;
    const double size = S * r.u(0.3, 0.9);
    const std::string mat = material("m" + std::to_string(k), true);
    json ob = {{"material", mat}};
    const int type = r.i(0, 5);
    const bool xf = r.p(0.5);
    json transform = json::object();
    if (type == 0) {
      ob["type"] = "sphere";
      ob["center"] = vec(px, py, pz);
      ob["radius"] = size;
      if (closedIndex < 0) closedIndex = int(objects.size()), closedCentre = vec(px, py, pz);
    } else if (type == 1) {
      ob["type"] = "icosphere";
      ob["subdivisions"] = r.i(0, 3);
      ob["center"] = xf ? vec(0, 0, 0) : vec(px, py, pz);
      ob["radius"] = xf ? 1.0 : size;
      if (xf) transform = {{"translate", vec(px, py, pz)}, {"scale", size}};
      if (closedIndex < 0) closedIndex = int(objects.size()), closedCentre = vec(px, py, pz);
    } else if (type == 2) {
      ob["type"] = "box";
      if (xf) {
        ob["min"] = vec(-1, -1, -1);
        ob["max"] = vec(1, 1, 1);
        transform = {{"translate", vec(px, py, pz)},
                     {"rotate_deg", vec(r.u(-90, 90), r.u(-180, 180), r.u(-90, 90))},
                     {"scale", vec(size * r.u(0.4, 1), size * r.u(0.4, 1), size * r.u(0.4, 1))}};
      } else {
        ob["min"] = vec(px - size, py - size, pz - size);
        ob["max"] = vec(px + size, py + size * r.u(0.3, 1), pz + size);
      }
      if (closedIndex < 0) closedIndex = int(objects.size()), closedCentre = vec(px, py, pz);
    } else if (type == 3) {
      ob["type"] = "quad";  // an upright panel, either winding
      const double a = r.u(0, 6.283185307179586), ca = std::cos(a) * size, sa = std::sin(a) * size;
      json c = json::array({vec(px - ca, py - size, pz - sa), vec(px + ca, py - size, pz + sa),
                            vec(px + ca, py + size, pz + sa), vec(px - ca, py + size, pz - sa)});
      if (r.p(0.5)) c = json::array({c[3], c[2], c[1], c[0]});
      ob["corners"] = c;
    } else if (type == 4) {
      ob["type"] = "triangles";  // a tetrahedron, with or without normals, either winding
      json pos = json::array();
      for (int v = 0; v < 4; ++v) pos.push_back(vec(px + size * r.u(-1, 1), py + size * r.u(-1, 1), pz + size * r.u(-1, 1)));
      ob["positions"] = pos;
      ob["indices"] = r.p(0.5) ? json::array({vec(0, 1, 2), vec(0, 3, 1), vec(1, 3, 2), vec(2, 3, 0)})
                               : json::array({vec(0, 2, 1), vec(0, 1, 3), vec(1, 2, 3), vec(2, 0, 3)});
    } else {
      ob["type"] = "mesh";
      const bool tea = r.p(0.3) && !o.teapot.empty();
      ob["file"] = (tea ? o.teapot : o.octahedron).string();
      // the teapot is about 6 units wide, the octahedron 2
      const double k = tea ? size / 3.0 : size;
      transform = {{"translate", vec(px, py, pz)}, {"rotate_deg", vec(r.u(-60, 60), r.u(-180, 180), 0)}, {"scale", k}};
    }
    if (!transform.empty()) ob["transform"] = transform;
    objects.push_back(ob);
  }
  s["objects"] = objects;
  s["materials"] = materials;
  json lights = json::array();
  for (int k = r.i(1, 3); k > 0; --k) {
    json l;
    if (r.p(0.6)) {
      l["type"] = "point";
      const double d = S * r.u(3, 10), az = r.u(0, 6.283185307179586), el = r.u(0.3, 1.4);
      l["position"] = vec(cx + d * std::cos(el) * std::cos(az), cy + d * std::sin(el), cz + d * std::cos(el) * std::sin(az));
    } else {
      l["type"] = "directional";
      l["direction"] = vec(r.u(-1, 1), -r.u(0.2, 1), r.u(-1, 1));
    }
    l["intensity"] = r.u(0.3, 1.0);
    l["shadows"] = r.p(0.7);
    lights.push_back(l);
  }
  s["lights"] = lights;
  // camera: outside the objects (most), low among them within the scene's bounds, or inside a
  // closed object
  const double mode = r.u();
  json cam = {{"up", vec(0, 1, 0)}, {"fov_y", r.u(25, 80)}};
  if (mode < 0.7 || (mode >= 0.85 && closedIndex < 0)) {
    const double d = S * r.u(4, 10), az = r.u(0, 6.283185307179586), el = r.u(0.05, 1.0);
    cam["eye"] = vec(cx + d * std::cos(el) * std::cos(az), cy + d * std::sin(el), cz + d * std::cos(el) * std::sin(az));
    cam["target"] = vec(cx, cy, cz);
  } else if (mode < 0.85) {
    cam["eye"] = vec(cx + S * r.u(-3, 3), oy + S * r.u(0.2, 0.7), cz + S * r.u(-3, 3));
    cam["target"] = vec(cx + S * r.u(-1, 1), oy + S * r.u(0.5, 1.5), cz + S * r.u(-1, 1));
  } else {
    cam["eye"] = closedCentre;
    const double az = r.u(0, 6.283185307179586);
    cam["target"] = vec(closedCentre[0].get<double>() + S * std::cos(az), closedCentre[1].get<double>() + S * r.u(-0.3, 0.3),
                        closedCentre[2].get<double>() + S * std::sin(az));
  }
  s["camera"] = cam;
  s["description"] = "differential test scene, seed " + std::to_string(seed);
  return s;
}

}  // namespace tegel::testing
