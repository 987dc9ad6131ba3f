// CompressStore for 32-bit lanes without Highway 1.0.3's per-call table copy (per-target
// header: include it after hwy/highway.h inside a foreach_target translation unit, as
// Highway's own -inl.h headers are included).
//
// On targets without a compress instruction (AVX2, SSE4, ...), Highway 1.0.3 builds the
// lane indices from a lookup table declared `constexpr` inside the function (x86_256-inl.h
// IndicesFromBits: 1 KiB; x86_128-inl.h: 256 bytes), and GCC 12 copies that table onto the
// stack at every call (`rep movsq`). The raster resolve compacts 11 streams per SIMD group,
// so on AVX2 about half of a Phong frame went into those copies (AVX-512, with its
// native compress, has none). compressStore() keeps the tables at namespace scope (built once, at
// compile time) and uses the same permutation as Highway: the selected lanes first, in
// order; like hn::CompressStore it may write all N lanes (the buffers have that padding)
// and returns the number of selected lanes. AVX-512 keeps the native vcompressps.
#ifndef TEGEL_SIMD_COMPRESS_TABLES_ONCE
#define TEGEL_SIMD_COMPRESS_TABLES_ONCE
#include <array>
#include <cstdint>

namespace tegel::simd {

// kCompress8[m]: for the 8-lane mask m, the source lane of each output lane, 4 bits each
// (lane k in bits 4k..4k+3): the set lanes of m in order, then the others.
constexpr std::array<uint32_t, 256> makeCompress8() {
  std::array<uint32_t, 256> t{};
  for (uint32_t m = 0; m < 256; ++m) {
    uint32_t packed = 0, k = 0;
    for (uint32_t pass = 0; pass < 2; ++pass)
      for (uint32_t i = 0; i < 8; ++i)
        if (((m >> i) & 1) == (pass == 0 ? 1u : 0u)) packed |= i << (4 * k++);
    t[m] = packed;
  }
  return t;
}
inline constexpr std::array<uint32_t, 256> kCompress8 = makeCompress8();
alignas(32) inline constexpr uint32_t kNibbleShift8[8] = {0, 4, 8, 12, 16, 20, 24, 28};

// kCompress4[m]: the same for 4 lanes, one 32-bit index per output lane.
constexpr std::array<std::array<uint32_t, 4>, 16> makeCompress4() {
  std::array<std::array<uint32_t, 4>, 16> t{};
  for (uint32_t m = 0; m < 16; ++m) {
    uint32_t k = 0;
    for (uint32_t pass = 0; pass < 2; ++pass)
      for (uint32_t i = 0; i < 4; ++i)
        if (((m >> i) & 1) == (pass == 0 ? 1u : 0u)) t[m][k++] = i;
  }
  return t;
}
alignas(16) inline constexpr std::array<std::array<uint32_t, 4>, 16> kCompress4 = makeCompress4();

}  // namespace tegel::simd
#endif  // TEGEL_SIMD_COMPRESS_TABLES_ONCE

#if defined(TEGEL_SIMD_COMPRESS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef TEGEL_SIMD_COMPRESS_INL_H_
#undef TEGEL_SIMD_COMPRESS_INL_H_
#else
#define TEGEL_SIMD_COMPRESS_INL_H_
#endif

#ifndef TEGEL_CORE_HWY_POLICY_H_
#error "include core/hwy_policy.h first in the translation unit (the Highway target policy)"
#endif

#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace tegel::simd {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

template <class D, class V, class M, typename T>
HWY_INLINE size_t compressStore(V v, M m, D d, T* HWY_RESTRICT p) {
  static_assert(sizeof(T) == 4, "32-bit lanes");
  constexpr size_t kN = hn::MaxLanes(d);
#if HWY_TARGET <= HWY_AVX3 || HWY_TARGET == HWY_SCALAR || HWY_TARGET == HWY_EMU128
  (void)kN;
  return hn::CompressStore(v, m, d, p);  // native compress, or no table
#else
  const hn::RebindToUnsigned<D> du;
  if constexpr (kN == 8) {
    uint8_t bits[8] = {0};
    hn::StoreMaskBits(d, m, bits);
    const auto packed = hn::Set(du, kCompress8[bits[0]]);
    const auto idx = hn::And(packed >> hn::Load(du, kNibbleShift8), hn::Set(du, 7u));
    hn::StoreU(hn::BitCast(d, hn::TableLookupLanes(hn::BitCast(du, v), hn::IndicesFromVec(du, idx))), d, p);
    return size_t(__builtin_popcount(bits[0]));
  } else if constexpr (kN == 4) {
    uint8_t bits[8] = {0};
    hn::StoreMaskBits(d, m, bits);
    const auto idx = hn::Load(du, kCompress4[bits[0] & 15].data());
    hn::StoreU(hn::BitCast(d, hn::TableLookupLanes(hn::BitCast(du, v), hn::IndicesFromVec(du, idx))), d, p);
    return size_t(__builtin_popcount(bits[0] & 15));
  } else {
    return hn::CompressStore(v, m, d, p);
  }
#endif
}

}  // namespace HWY_NAMESPACE
}  // namespace tegel::simd
HWY_AFTER_NAMESPACE();

#endif  // TEGEL_SIMD_COMPRESS_INL_H_
