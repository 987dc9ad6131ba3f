// The rasterizer comparison scene shared by bench_raster and bench/peers/llvmpipe_compare:
// a unit icosphere of 1,310,720 triangles (subdivision 8) seen from 3 units away, one point
// light, Blinn-Phong, 1920x1080.
#pragma once

namespace tegel::bench {

inline constexpr const char* kIcosphereScene = R"({ "version": 1,
  "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 45 },
  "image": { "width": 1920, "height": 1080, "background": [0.05, 0.05, 0.08] },
  "render": { "shading": "phong", "specular": "blinn", "max_depth": 0, "cull_backfaces": true },
  "ambient": 0.1,
  "lights": [ { "type": "point", "position": [2, 3, 4], "intensity": 1.0, "shadows": false } ],
  "materials": { "m": { "diffuse": [0.8, 0.5, 0.3], "specular": 0.5, "shininess": 32 } },
  "objects": [ { "type": "icosphere", "center": [0, 0, 0], "radius": 1, "subdivisions": 8, "material": "m" } ] })";

}  // namespace tegel::bench
