// Internal data of the raster backend shared between the scalar pipeline stages
// (raster_backend.cpp, clip.cpp) and the SIMD kernels (raster_simd.cpp and the per-stage
// headers it instantiates: tri_setup-inl.h, tile_raster-inl.h, resolve-inl.h,
// tile_output-inl.h).
//
// Conventions:
//  - Raster space: x right, y down, pixel (i, j) has its centre at (i + 0.5, j + 0.5), the
//    same sampling as CameraFrame::rayDirection, so images align with the ray tracers.
//  - Fixed point: raster coordinates carry kSubBits = 8 fractional bits (1/256 pixel).
//    Vertices are kept inside a guard band of |x|, |y| <= kGuardBand = 2^15 pixels (twice the
//    largest image, 16384), so fixed coordinates fit in 24 bits; edge coefficients
//    (differences) in 25 bits and edge values A*x + B*y + C in 51 bits: int64 never
//    overflows. Triangles outside the guard band or crossing the near plane are clipped
//    exactly in homogeneous clip space (clip.cpp).
//  - Edge functions: after orientation, E_ab(P) = (Xb - Xa)(Py - Ya) - (Yb - Ya)(Px - Xa) is
//    positive inside. Top-left fill rule: a sample exactly on an edge belongs to the triangle
//    iff the edge's inward normal (A, B) = (Ya - Yb, Xb - Xa) has A > 0 or (A == 0, B > 0);
//    this is implemented as a bias of -1 on the other edges, so "covered" is
//    (E0 + b0) | (E1 + b1) | (E2 + b2) >= 0. Two triangles sharing an edge see opposite
//    (A, B), so exactly one of them owns a sample on it.
//  - Depth: q = 1 / w (w = view depth, distance along the forward axis), linear in screen
//    space; larger q is nearer; the cleared buffer holds q = 0 (infinitely far). A sample
//    passes the depth test iff q > stored (first triangle in bin order wins ties).
//  - Blocks: a tile is split into 8x8-pixel blocks (kBlock), each stored contiguously (64
//    entries, row-major inside the block), so SIMD coverage works a block at a time.
#pragma once

#include "core/stats.h"

#include <array>
#include <cstdint>
#include <vector>

namespace tegel::raster {

constexpr int kSubBits = 8;
constexpr int32_t kSubPixel = 1 << kSubBits;       // 256 fixed units per pixel
constexpr int32_t kHalfPixel = kSubPixel / 2;      // pixel centre offset
constexpr double kGuardBand = 32768.0;              // |x|, |y| limit in pixels (see above)
constexpr int kBlock = 8;                           // hierarchical-z block edge in pixels
constexpr int kBlockPixels = kBlock * kBlock;
constexpr uint32_t kNoTriangle = 0xffffffffu;
constexpr int32_t kAttrStride = 8;  // floats per vertex record of the resolve stage (32 bytes)
// Triangles whose edge coefficients satisfy |A| + |B| <= kSmallEdge (in fixed units, i.e.
// edges shorter than 1024 pixels per axis sum) evaluate partial blocks in 32-bit lanes:
// values inside an 8x8 block stay within 14 * 256 * 2^18 < 2^30. Larger ones use int64.
constexpr int64_t kSmallEdge = int64_t(1) << 18;

// Vertex-stage flags (per vertex; a triangle needs clipping if any vertex has any of them).
enum VertexFlag : uint32_t {
  kOutNear = 1u << 0,    // w <= near (or not finite)
  kOutLeft = 1u << 1,    // x < -guard
  kOutRight = 1u << 2,   // x > +guard
  kOutTop = 1u << 3,     // y < -guard
  kOutBottom = 1u << 4,  // y > +guard
  kOutAny = 0x1f,
  kInvalid = 1u << 5,    // non-finite camera-relative position
};

// Vertex stage output: snapped raster position and 1/w. 16 bytes, one load per vertex.
struct VertexOut {
  int32_t x, y;  // fixed point (kSubBits), valid when flags == 0
  float q;       // 1 / w
  uint32_t flags;
};

// A binned triangle, snapped and oriented (and for triangles crossing the near plane or the
// guard band, one triangle of the clipped polygon). Bins hold these records themselves (as
// llvmpipe's bins hold setup data), so a tile streams its triangles sequentially instead
// of gathering three vertices each.
struct BinnedTri {
  int32_t x[3], y[3];
  float q[3];
  uint32_t tri;  // the scene triangle (attributes come from it)
};

// Everything the tile rasterizer needs for one sample layer of one tile.
struct TileRasterJob {
  // inputs
  const BinnedTri* tris = nullptr;  // the tile's bin, in triangle order
  size_t count = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // tile pixel rectangle [x0, x1) x [y0, y1)
  int blocksX = 0, blocksY = 0;         // blocks covering the tile (rounded up)
  int32_t sampleX = 0, sampleY = 0;     // sample offset from the pixel centre, fixed units
  bool hiz = true;
  bool depthOnly = false;     // no triangle ids
  uint32_t* coverage = nullptr;  // non-null: +1 per covered sample (no depth test), block layout
  // tile buffers (block layout), cleared by the caller: q = 0, id = kNoTriangle
  float* depth = nullptr;
  uint32_t* id = nullptr;
  float* blockFar = nullptr;  // per block: smallest q stored (farthest), conservative
  uint8_t* touched = nullptr;  // per block: 1 once any sample was stored (caller clears to 0);
                               // optional (null: no fast path for first writes)
  // outputs
  uint64_t trianglesHizRejected = 0, blocksHizRejected = 0, blocksTested = 0, fragments = 0;
};

// Rasterizes the job's bin into its visibility buffer (SIMD, Highway dynamic dispatch).
void rasterTile(TileRasterJob& job);
// The same with one lane per pixel and no SIMD: the reference the SIMD kernel is tested
// against (coverage, depth and ids must match exactly).
void rasterTileScalar(TileRasterJob& job);

// Reconstruction of the visible samples of one layer of one tile (SIMD): for every sample
// with a triangle id, the pixel's ray is intersected with that triangle (camera-relative,
// Moeller-Trumbore), giving perspective-correct barycentrics and the view depth. Gouraud
// samples get their interpolated vertex colour at once; flat and Phong samples are
// appended (compacted, SoA) to the shading batch with the tile pixel they belong to.
struct ResolveJob {
  // tile (block layout) inputs
  const uint32_t* id = nullptr;
  const float* q = nullptr;  // 1/w from the rasterizer (fallback depth for edge-on hits)
  int x0 = 0, y0 = 0, blocksX = 0, blocksY = 0;
  float sampleX = 0, sampleY = 0;  // sample offset from the pixel centre, pixels
  // camera: d(x, y) = forward + sx(x) right + sy(y) up, sx = ax * x + bx, sy = ay * y + by
  float fwd[3], right[3], up[3];
  float ax = 0, bx = 0, ay = 0, by = 0;
  // scene (records laid out for one cache line per fetch: resolve gathers at random)
  // per triangle 4 words: vertex indices i0, i1, i2 and material << 2 | model, where model
  // is the ShadingModel value or 3 = Phong with the face normal
  const uint32_t* triInfo = nullptr;
  // per vertex kAttrStride floats: camera-relative position, then the normal (Phong
  // meshes) or the vertex colour (Gouraud meshes)
  const float* attr = nullptr;
  const float *fnx = nullptr, *fny = nullptr, *fnz = nullptr;  // face normals
  // outputs (block layout), every sample of the tile written: colour of Gouraud samples and
  // the background where no triangle was seen (flat and Phong samples: filled in from the
  // shading batch by the caller), view depth of every visible sample, +inf elsewhere
  float *outR = nullptr, *outG = nullptr, *outB = nullptr, *depth = nullptr;
  float background[3] = {0, 0, 0};
  // gather every sample's triangle record for the tile first and prefetch its vertex
  // records (pays off where the records do not fit the caches; see resolveTile)
  bool gatherAhead = false;
  // shading batch (capacity: tile samples + 16)
  float *sPx, *sPy, *sPz, *sNx, *sNy, *sNz, *sEx, *sEy, *sEz;
  uint32_t* sMaterial = nullptr;
  uint32_t* sPixel = nullptr;
  size_t count = 0;    // out: samples appended to the batch
  size_t visible = 0;  // out: samples with a triangle
};
void resolveTile(ResolveJob& job);

// One tile row out of the block-layout colour (r, g, b) and depth planes: rgbOut gets
// 3 * tw interleaved floats, depthOut tw floats; rowAt is the row's first sample in the
// first block column (SIMD).
// View depth 1/q of a depth-only layer (block layout; +inf where nothing was drawn, which
// a block's `touched` flag of 0 says) into the tile's framebuffer rows: out is the tile's
// first pixel, stride the framebuffer width (SIMD).
void depthTile(const float* q, const uint8_t* touched, int bxN, int byN, int tw, int th, float* out,
               size_t stride);
void interleaveRow(const float* r, const float* g, const float* b, const float* depth, size_t rowAt, int tw,
                   float* rgbOut, float* depthOut);

// Floor division by a positive divisor.
inline int64_t floorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

}  // namespace tegel::raster
