// SIMD lighting kernel (docs/scene-format.md lighting model) over a structure-of-arrays batch, written
// once against a Highway descriptor of W float lanes and compiled by Highway for every x86
// target (AVX3 = AVX-512, AVX2, SSE4, SSSE3, EMU128/SCALAR), chosen at run time
// (foreach_target.h + HWY_EXPORT + HWY_DYNAMIC_DISPATCH). The effect set and the arithmetic
// are template parameters (kSpec, kChecker, kShadows, kBlinn, kFast): one instantiation is
// picked per batch, and the inner loop has no branch on an effect.
//
// Per vector of W samples (step comments in the kernel):
//   gather material -> normalise e and n, flip n toward e -> per light: l, n.l, Lambert,
//   specular power -> c = cr*(ca + sum cl*max(0,n.l)) + ks*sum cl*spec^p.
//
// Specular numerics. For unit n and h, 1 - n.h = |n - h|^2 / 2, and for unit e and r,
// 1 - e.r = |e - r|^2 / 2. The kernel computes d = 1 - cos from the difference vector and
// cos^p = exp(p * log1p(-d)): near the highlight centre, where the huge exponents matter,
// d keeps its relative precision (a float dot product would round cos to 1 - k*2^-24 and
// then x^p amplifies that error p times: condition number of x^p is p). What is left is
// the rounding of the normalised vectors themselves (about 2^-24 per component), which
// moves d by about |n-h| * 2^-24; with p*d ~ k for a visible highlight (value e^-k) the
// relative error of the term is about p * |n-h| * 2^-24 = sqrt(2 k p) * 2^-24, e.g. 1e-5 at
// p = 10^4, k = 2. Blinn adds a factor 1/|e + l| (normalising e + l amplifies the rounding of
// the unit e and l; large where the eye looks almost against the light). Measured over 10^6
// random samples per model (tests/test_shading.cpp, max |simd - ref| / max(|ref|, 1e-3)):
//   exponent        [1,10)   [10,100)  [100,1e3)  [1e3,1e4]
//   Phong exact     1e-5     4e-6      7e-6       2.2e-5
//   Blinn exact     2e-6     2.3e-5    5.6e-5     4.9e-4   (the 1/|e + l| cases)
// (worst target of each column) 99.92% (Blinn) and 99.995% (Phong) of channels are within
// 1e-5; every sample is within the conditioned bound the test states (worst error/bound
// 0.65, Phong on the 4-lane targets).
//
// Exact mode (MathMode::Exact): no division on AVX-512 and no library transcendental:
// normalisation by invSqrt (rsqrt14 + a Newton step on AVX-512, within a quarter ULP of a
// rounded Div(1, Sqrt(x)); Div + Sqrt on the other targets) and the table-driven
// log2 / exp2 of powOneMinus (about 3 ULP times the conditioning 1 + |y| of 2^y). Div and
// Sqrt had bounded the AVX-512 kernel: they share one unpipelined divider, and hwy's Log1p
// added two divisions per light. Materials: a permute per parameter where all of them fit
// in one vector (up to 16 on AVX-512), not a gather.
// Fast mode (MathMode::Fast, `--math fast`): no division and no library transcendental:
//  - normalisation: ApproximateReciprocalSqrt (rsqrt14 on AVX-512: 2^-14 relative;
//    rsqrtps on SSE4/AVX2: 1.5 * 2^-12) plus one Newton-Raphson step (relative error
//    about 1.5 * e0^2 < 1e-6; the one-lane targets use sqrt + div, see invSqrt). Measured
//    without the Newton step: max error 0.4 (AVX3) and 0.64 (AVX2) at exponents >= 1e3,
//    7% at [100, 1e3), only 25-55% of channels within 1e-5, for an 8% saving (Blinn,
//    4 lights, AVX3): the step stays. With it, fast mode is as accurate as exact mode up to
//    the pow approximation below (measured max 1.4e-5 .. 5e-4 by exponent range, the same
//    conditioning-limited cases).
//  - pow: log2/exp2 by bit tricks. cos = 2^k * m, m in (0.5, 1], d' = 1 - m (for k = 0 the
//    accurate d itself; else exact by Sterbenz), log2(cos) = k - d' * Q(d') with Q a
//    degree-5 polynomial for -log2(1-d)/d on [0, 0.5] (max relative error 6.5e-6);
//    2^y = 2^floor(y) * R(frac(y)) with R of degree 4 on [0, 1) (max relative error 2.6e-6),
//    the power of two built in the exponent bits; y < -126 gives 0. Coefficients: Lawson
//    (iteratively reweighted least squares) near-minimax fits of the relative error.
//    Relative error of spec^p: about |y| * ln2 * 6.5e-6 + 2.6e-6, i.e. < 5e-5 wherever
//    the term is above 1e-3 of its maximum (|y| < 10).
//  Fast-mode results differ between targets (each has its own rsqrt estimate); on one
//  machine they are still deterministic (same target for every tile and thread).
#include "core/hwy_policy.h"

#include "shading.h"

#include <array>
#include <utility>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "core/shading_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace tegel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// 1/sqrt(x). Fast mode: the hardware estimate plus one Newton-Raphson step. Exact mode: the
// same where the estimate has 14 bits (AVX-512's rsqrt14: the step leaves at most 1.73 ULP,
// against 1.49 ULP for a rounded Div(1, Sqrt(x)), mean 0.35 ULP for both, over every float
// in [1, 4) sampled 1 in 16), Div + Sqrt elsewhere (rsqrtps has 11.6 bits: one step leaves
// 3.4 ULP). Div and Sqrt share one unpipelined divider: with four to ten normalisations per
// sample they, not the FMA units, bounded the AVX-512 kernel.
template <bool kFast, class D, class V>
HWY_INLINE V invSqrt(D d, V x) {
  // The one-lane targets have no hardware estimate (theirs is the 0x5F3759DF bit trick plus
  // a Newton step, 1.75e-3, which would need two more steps): there scalar sqrt + div is
  // the faster choice in fast mode too.
  constexpr bool kOneLane = HWY_TARGET == HWY_SCALAR || HWY_TARGET == HWY_EMU128;
  constexpr bool kEstimate14 = HWY_TARGET <= HWY_AVX3;
  if constexpr ((kFast && !kOneLane) || kEstimate14) {
    const V y = hn::ApproximateReciprocalSqrt(x);
    // Newton: y' = y * (1.5 - 0.5 * x * y^2)
    const V hx = hn::Mul(x, hn::Set(d, 0.5f));
    return hn::Mul(y, hn::NegMulAdd(hx, hn::Mul(y, y), hn::Set(d, 1.5f)));
  } else {
    return hn::Div(hn::Set(d, 1.0f), hn::Sqrt(x));
  }
}

// 16-entry table lookup: one permute where a vector holds 16 floats (AVX-512), a gather
// from the table elsewhere. `table` has 16 entries, idx is in [0, 16).
template <class D, class VI>
HWY_INLINE hn::Vec<D> lookup16(D d, const float* HWY_RESTRICT table, VI idx) {
  if constexpr (HWY_LANES(float) == 16) {
    return hn::TableLookupLanes(hn::LoadU(d, table), hn::IndicesFromVec(d, idx));
  } else {
    return hn::GatherIndex(d, table, idx);
  }
}

// log2 table of the exact-mode pow: z in [0.69921875, 1.3984375) is cut into 16 intervals by
// the top 4 mantissa bits of z - 0.69921875 (as in glibc's logf); per interval 1/c (c = the
// interval's centre, c = 1 in the interval holding 1, so that log2 is exact there) and
// log2(c), rounded to float from double.
alignas(64) constexpr float kLog2InvC[16] = {
    1.3989070653915405f, 1.3403141498565674f, 1.286432147026062f,  1.2367149591445923f,
    1.1906976699829102f, 1.147982120513916f,  1.1082251071929932f, 1.0711296796798706f,
    1.0364372730255127f, 1.0f,                0.9481481313705444f, 0.8951048851013184f,
    0.8476821184158325f, 0.805031418800354f,  0.7664670944213867f, 0.7314285635948181f};
alignas(64) constexpr float kLog2C[16] = {
    -0.4843001365661621f, -0.42257118225097656f, -0.36337536573410034f, -0.3065130114555359f,
    -0.25180715322494507f, -0.19910016655921936f, -0.14825095236301422f, -0.09913315623998642f,
    -0.051632802933454514f, 0.0f, 0.07681562006473541f, 0.15987135469913483f,
    0.23840473592281342f, 0.31288301944732666f, 0.3837042450904846f, 0.4512111246585846f};

// (1 - dd)^p for dd in [0, 1] (dd = 1 - cos, accurate near 0), p >= 0.
template <bool kFast, class D, class V>
HWY_INLINE V powOneMinus(D d, V dd, V p) {
  if constexpr (!kFast) {
    // No division (hwy's Log1p had two, on the divider the normalisations also need):
    // c = 1 - dd as c + clo exactly (Fast2Sum, |dd| <= 1); c = 2^k z, z in [0.699, 1.398);
    // r = (z + clo 2^-k) / c_i - 1 by two FMA, |r| < 0.0297; log2(1 + r) = r Q(r), Q of
    // degree 4 (relative error 2.5e-10); log2(1 - dd) = k + log2(c_i) + r Q(r). Then
    // 2^y = 2^n R(f), n = round(y), f in [-1/2, 1/2], R of degree 6 (relative error 1.9e-9).
    // Coefficients: Lawson near-minimax fits of the relative error, rounded to float. clo
    // keeps dd's relative precision where 1 - dd rounds (the highlight centre, where the
    // exponent is large). Measured over 2e7 (dd, p) pairs against double pow: within 3 ULP
    // times (1 + |y|), the conditioning of 2^y in float, about twice a correctly rounded
    // float log1p, multiply and exp.
    const hn::RebindToSigned<D> di;
    V c = hn::Sub(hn::Set(d, 1.0f), dd);
    const V clo = hn::Sub(hn::Sub(hn::Set(d, 1.0f), c), dd);
    c = hn::Max(c, hn::Set(d, 1e-30f));  // dd = 1: a large negative log, 0^p = 0 (p > 0)
    const auto bits = hn::BitCast(di, c);
    const auto tmp = hn::Sub(bits, hn::Set(di, 0x3f330000));
    const auto idx = hn::And(hn::ShiftRight<19>(tmp), hn::Set(di, 15));
    const auto k = hn::ShiftRight<23>(tmp);  // arithmetic
    const V z = hn::BitCast(d, hn::Sub(bits, hn::And(tmp, hn::Set(di, int32_t(0xff800000u)))));
    const V invScale = hn::BitCast(d, hn::ShiftLeft<23>(hn::Sub(hn::Set(di, 127), k)));  // 2^-k
    const V invc = lookup16(d, kLog2InvC, idx);
    V r = hn::MulAdd(z, invc, hn::Set(d, -1.0f));
    r = hn::MulAdd(hn::Mul(clo, invScale), invc, r);
    V q = hn::Set(d, 0.2888084053993225f);
    q = hn::MulAdd(q, r, hn::Set(d, -0.36094310879707336f));
    q = hn::MulAdd(q, r, hn::Set(d, 0.48089826107025146f));
    q = hn::MulAdd(q, r, hn::Set(d, -0.721347451210022f));
    q = hn::MulAdd(q, r, hn::Set(d, 1.4426950216293335f));
    const V log2c = hn::MulAdd(r, q, hn::Add(hn::ConvertTo(d, k), lookup16(d, kLog2C, idx)));
    // y = p log2(1 - dd) <= 0; below -126 the result is 0
    const V y = hn::Max(hn::Mul(p, log2c), hn::Set(d, -127.0f));
    const V n = hn::Round(y);
    const V f = hn::Sub(y, n);
    V e = hn::Set(d, 0.0001534580806037411f);
    e = hn::MulAdd(e, f, hn::Set(d, 0.0013399932067841291f));
    e = hn::MulAdd(e, f, hn::Set(d, 0.009618489071726799f));
    e = hn::MulAdd(e, f, hn::Set(d, 0.05550328642129898f));
    e = hn::MulAdd(e, f, hn::Set(d, 0.24022646248340607f));
    e = hn::MulAdd(e, f, hn::Set(d, 0.6931471824645996f));
    e = hn::MulAdd(e, f, hn::Set(d, 1.0f));
    const V scale = hn::BitCast(d, hn::ShiftLeft<23>(hn::Add(hn::ConvertTo(di, n), hn::Set(di, 127))));
    return hn::IfThenZeroElse(hn::Lt(y, hn::Set(d, -126.0f)), hn::Mul(e, scale));
  } else {
    const hn::RebindToSigned<D> di;
    // cos = 2^k * m, m in (0.5, 1]
    const V c = hn::Sub(hn::Set(d, 1.0f), dd);
    const auto big = hn::Gt(c, hn::Set(d, 0.5f));
    const auto bits = hn::BitCast(di, c);
    // exponent of c relative to [0.5, 1): e = ((bits >> 23) & 0xff) - 126
    const auto e = hn::Sub(hn::ShiftRight<23>(bits), hn::Set(di, 126));
    // mantissa scaled into [0.5, 1): keep mantissa bits, exponent of 0.5 (0x3f000000)
    const V m = hn::BitCast(d, hn::Or(hn::And(bits, hn::Set(di, 0x007fffff)),
                                      hn::Set(di, 0x3f000000)));
    const V k = hn::IfThenZeroElse(big, hn::ConvertTo(d, e));
    const V dp = hn::IfThenElse(big, dd, hn::Sub(hn::Set(d, 1.0f), m));
    // Q(d') ~ -log2(1 - d') / d' on [0, 0.5]
    V q = hn::Set(d, 1.22100987f);
    q = hn::MulAdd(q, dp, hn::Set(d, -0.448741024f));
    q = hn::MulAdd(q, dp, hn::Set(d, 0.58189785f));
    q = hn::MulAdd(q, dp, hn::Set(d, 0.452537377f));
    q = hn::MulAdd(q, dp, hn::Set(d, 0.722639029f));
    q = hn::MulAdd(q, dp, hn::Set(d, 1.44268568f));
    const V log2c = hn::NegMulAdd(dp, q, k);
    // y = p * log2(cos) <= 0; below -126 the result is 0 (and c = 0 lands there too)
    const V y = hn::Max(hn::Mul(p, log2c), hn::Set(d, -127.0f));
    const V yi = hn::Floor(y);
    const V f = hn::Sub(y, yi);
    V r = hn::Set(d, 0.0135341387f);
    r = hn::MulAdd(r, f, hn::Set(d, 0.0520115168f));
    r = hn::MulAdd(r, f, hn::Set(d, 0.241442724f));
    r = hn::MulAdd(r, f, hn::Set(d, 0.693003841f));
    r = hn::MulAdd(r, f, hn::Set(d, 1.00000259f));
    const auto ei = hn::Add(hn::ConvertTo(di, yi), hn::Set(di, 127));
    const V scale = hn::BitCast(d, hn::ShiftLeft<23>(ei));
    return hn::IfThenZeroElse(hn::Lt(y, hn::Set(d, -126.0f)), hn::Mul(r, scale));
  }
}

template <bool kSpec, bool kChecker, bool kShadows, bool kBlinn, bool kFast>
HWY_NOINLINE void shadeKernel(const ShadingSetup& s, const SampleBatch& b) {
  const hn::ScalableTag<float> d;
  const hn::RebindToSigned<decltype(d)> di;
  using V = hn::Vec<decltype(d)>;
  const size_t W = hn::Lanes(d);
  const size_t nLights = s.lights.size();
  const V zero = hn::Zero(d);
  const V half = hn::Set(d, 0.5f);
  const V one = hn::Set(d, 1.0f);
  const int32_t* lightMask = reinterpret_cast<const int32_t*>(b.lightMask);
  const auto lastMaterial = hn::Set(hn::RebindToUnsigned<decltype(d)>(),
                                    static_cast<uint32_t>(s.materials.size() - 1));
  const bool tableMaterials = s.materials.size() <= W;

  for (size_t i = 0; i < b.count; i += W) {
    // material ids; padded tail lanes read material 0 (always valid) and are not stored
    // (unsigned min: out-of-range ids shade as the last material, as in the reference)
    const hn::RebindToUnsigned<decltype(d)> du;
    auto mid = hn::BitCast(di, hn::Min(hn::LoadU(du, b.material + i), lastMaterial));
    const bool tail = i + W > b.count;
    const auto live = hn::FirstN(d, b.count - i);
    if (tail) mid = hn::IfThenElseZero(hn::RebindMask(di, live), mid);

    // surface data
    const V px = hn::LoadU(d, b.px + i), py = hn::LoadU(d, b.py + i), pz = hn::LoadU(d, b.pz + i);
    V nx = hn::LoadU(d, b.nx + i), ny = hn::LoadU(d, b.ny + i), nz = hn::LoadU(d, b.nz + i);
    V ex = hn::LoadU(d, b.ex + i), ey = hn::LoadU(d, b.ey + i), ez = hn::LoadU(d, b.ez + i);

    // material parameters: one broadcast when every lane has the same material (the
    // common case inside a tile), else per-lane gathers
    V crR, crG, crB, amb, shin = zero, ksR = zero, ksG = zero, ksB = zero;
    V chkInv = zero, chkOffX = zero, chkOffZ = zero, chkIs = zero;
    V chkAR = zero, chkAG = zero, chkAB = zero, chkBR = zero, chkBG = zero, chkBB = zero;
    auto chkPar = hn::Zero(di);
    auto fetchAll = [&](auto fetch, auto fetchInt) HWY_ATTR {
      crR = fetch(s.kdR.data());
      crG = fetch(s.kdG.data());
      crB = fetch(s.kdB.data());
      amb = fetch(s.ambient.data());
      if constexpr (kSpec) {
        shin = fetch(s.shininess.data());
        ksR = fetch(s.ksR.data());
        ksG = fetch(s.ksG.data());
        ksB = fetch(s.ksB.data());
      }
      if constexpr (kChecker) {
        chkInv = fetch(s.chkInvScale.data());
        chkOffX = fetch(s.chkOffX.data());
        chkOffZ = fetch(s.chkOffZ.data());
        chkIs = fetch(s.hasChecker.data());
        chkAR = fetch(s.chkAR.data());
        chkAG = fetch(s.chkAG.data());
        chkAB = fetch(s.chkAB.data());
        chkBR = fetch(s.chkBR.data());
        chkBG = fetch(s.chkBG.data());
        chkBB = fetch(s.chkBB.data());
        chkPar = fetchInt(s.chkParity.data());
      }
    };
    const int32_t m0 = hn::GetLane(mid);
    if (hn::AllTrue(di, hn::Eq(mid, hn::Set(di, m0)))) {
      fetchAll([&](const float* a) HWY_ATTR { return hn::Set(d, a[m0]); },
               [&](const int32_t* a) HWY_ATTR { return hn::Set(di, a[m0]); });
    } else if (tableMaterials) {
      // every material fits one vector: a permute per parameter instead of a gather (on
      // AVX-512 a 16-lane gather is 16 loads; the parameter arrays are padded to 16)
      const auto ix = hn::IndicesFromVec(d, mid);
      fetchAll([&](const float* a) HWY_ATTR { return hn::TableLookupLanes(hn::LoadU(d, a), ix); },
               [&](const int32_t* a) HWY_ATTR {
                 return hn::TableLookupLanes(hn::LoadU(di, a), hn::IndicesFromVec(di, mid));
               });
    } else {
      fetchAll([&](const float* a) HWY_ATTR { return hn::GatherIndex(d, a, mid); },
               [&](const int32_t* a) HWY_ATTR { return hn::GatherIndex(di, a, mid); });
    }

    // diffuse colour cr (checker in world x/z: origin folded into per-material offsets)
    if constexpr (kChecker) {
      const V cx = hn::Floor(hn::MulAdd(px, chkInv, chkOffX));
      const V cz = hn::Floor(hn::MulAdd(pz, chkInv, chkOffZ));
      const auto cell = hn::Add(hn::Add(hn::ConvertTo(di, cx), hn::ConvertTo(di, cz)), chkPar);
      const auto odd = hn::RebindMask(d, hn::TestBit(cell, hn::Set(di, 1)));
      const auto isChk = hn::Gt(chkIs, zero);
      const auto useA = hn::AndNot(odd, isChk);
      const auto useB = hn::And(odd, isChk);
      crR = hn::IfThenElse(useB, chkBR, hn::IfThenElse(useA, chkAR, crR));
      crG = hn::IfThenElse(useB, chkBG, hn::IfThenElse(useA, chkAG, crG));
      crB = hn::IfThenElse(useB, chkBB, hn::IfThenElse(useA, chkAB, crB));
    }

    // unit e; unit n flipped toward e (sign of n.e xor-ed into n)
    {
      const V ie = invSqrt<kFast>(d, hn::MulAdd(ex, ex, hn::MulAdd(ey, ey, hn::Mul(ez, ez))));
      ex = hn::Mul(ex, ie);
      ey = hn::Mul(ey, ie);
      ez = hn::Mul(ez, ie);
      V in = invSqrt<kFast>(d, hn::MulAdd(nx, nx, hn::MulAdd(ny, ny, hn::Mul(nz, nz))));
      const V ne = hn::MulAdd(nx, ex, hn::MulAdd(ny, ey, hn::Mul(nz, ez)));
      in = hn::Xor(in, hn::And(ne, hn::SignBit(d)));
      nx = hn::Mul(nx, in);
      ny = hn::Mul(ny, in);
      nz = hn::Mul(nz, in);
    }

    auto vis = hn::Set(di, -1);  // light visibility bits (kShadows only)
    if constexpr (kShadows) {
      if (lightMask) vis = hn::LoadU(di, lightMask + i);
    }
    (void)vis;

    V difR = amb;  // ca + sum cl * max(0, n.l)
    V difG = difR, difB = difR;
    V spR = zero, spG = zero, spB = zero;  // sum cl * spec^p
    for (size_t li = 0; li < nLights; ++li) {
      // direction to the light (per-light branch, uniform over the batch)
      V lx, ly, lz;
      if (s.lIsPoint[li] != 0.0f) {
        lx = hn::Sub(hn::Set(d, s.lPX[li]), px);
        ly = hn::Sub(hn::Set(d, s.lPY[li]), py);
        lz = hn::Sub(hn::Set(d, s.lPZ[li]), pz);
        const V il = invSqrt<kFast>(d, hn::MulAdd(lx, lx, hn::MulAdd(ly, ly, hn::Mul(lz, lz))));
        lx = hn::Mul(lx, il);
        ly = hn::Mul(ly, il);
        lz = hn::Mul(lz, il);
      } else {
        lx = hn::Set(d, s.lDX[li]);
        ly = hn::Set(d, s.lDY[li]);
        lz = hn::Set(d, s.lDZ[li]);
      }
      // Lambert, masked by n.l > 0 and by visibility
      const V nl = hn::MulAdd(nx, lx, hn::MulAdd(ny, ly, hn::Mul(nz, lz)));
      auto lit = hn::Gt(nl, zero);
      if constexpr (kShadows)
        lit = hn::And(lit, hn::RebindMask(d, hn::TestBit(vis, hn::Set(di, int32_t(1u << li)))));
      const V nlc = hn::IfThenElseZero(lit, nl);
      const V clR = hn::Set(d, s.lR[li]), clG = hn::Set(d, s.lG[li]), clB = hn::Set(d, s.lB[li]);
      difR = hn::MulAdd(clR, nlc, difR);
      difG = hn::MulAdd(clG, nlc, difG);
      difB = hn::MulAdd(clB, nlc, difB);

      // specular (skipped when no lane is lit: a light behind a whole vector of samples)
      if constexpr (kSpec) if (!hn::AllFalse(d, lit)) {
        // d = 1 - cos from the difference of two unit vectors
        V dx, dy, dz;
        if constexpr (kBlinn) {
          V hx = hn::Add(ex, lx), hy = hn::Add(ey, ly), hz = hn::Add(ez, lz);
          const V ih = invSqrt<kFast>(d, hn::MulAdd(hx, hx, hn::MulAdd(hy, hy, hn::Mul(hz, hz))));
          dx = hn::NegMulAdd(hx, ih, nx);
          dy = hn::NegMulAdd(hy, ih, ny);
          dz = hn::NegMulAdd(hz, ih, nz);
        } else {
          // r = 2(n.l)n - l;  e - r
          const V nl2 = hn::Add(nl, nl);
          dx = hn::Sub(ex, hn::MulSub(nl2, nx, lx));
          dy = hn::Sub(ey, hn::MulSub(nl2, ny, ly));
          dz = hn::Sub(ez, hn::MulSub(nl2, nz, lz));
        }
        V dd = hn::Mul(half, hn::MulAdd(dx, dx, hn::MulAdd(dy, dy, hn::Mul(dz, dz))));
        dd = hn::Min(dd, one);  // cos <= 0 -> 0^p; also maps a NaN h (e = -l) to 1
        const V pw = hn::IfThenElseZero(lit, powOneMinus<kFast>(d, dd, shin));
        spR = hn::MulAdd(clR, pw, spR);
        spG = hn::MulAdd(clG, pw, spG);
        spB = hn::MulAdd(clB, pw, spB);
      }
    }

    // c = cr * (ca + sum cl max(0,n.l)) + ks * sum cl spec^p
    V outR = hn::Mul(crR, difR), outG = hn::Mul(crG, difG), outB = hn::Mul(crB, difB);
    if constexpr (kSpec) {
      outR = hn::MulAdd(ksR, spR, outR);
      outG = hn::MulAdd(ksG, spG, outG);
      outB = hn::MulAdd(ksB, spB, outB);
    }
    if (!tail) {
      hn::StoreU(outR, d, b.outR + i);
      hn::StoreU(outG, d, b.outG + i);
      hn::StoreU(outB, d, b.outB + i);
    } else {
      hn::BlendedStore(outR, live, d, b.outR + i);
      hn::BlendedStore(outG, live, d, b.outG + i);
      hn::BlendedStore(outB, live, d, b.outB + i);
    }
  }
}

using KernelFn = void (*)(const ShadingSetup&, const SampleBatch&);

// Table of the 32 instantiations, indexed by the variant bits (see variantIndex below).
template <size_t... I>
constexpr auto makeTable(std::index_sequence<I...>) {
  return std::array<KernelFn, sizeof...(I)>{
      &shadeKernel<(I & 1) != 0, (I & 2) != 0, (I & 4) != 0, (I & 8) != 0, (I & 16) != 0>...};
}

void shadeBatchTarget(const ShadingSetup& s, const SampleBatch& b, uint32_t variant) {
  static constexpr auto kTable = makeTable(std::make_index_sequence<32>());
  kTable[variant & 31](s, b);
}

int lanesTarget() { return static_cast<int>(hn::Lanes(hn::ScalableTag<float>())); }

}  // namespace HWY_NAMESPACE
}  // namespace tegel
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace tegel {

HWY_EXPORT(shadeBatchTarget);
HWY_EXPORT(lanesTarget);

void shadeBatch(const ShadingSetup& setup, const SampleBatch& batch, uint32_t effects) {
  if (batch.count == 0) return;
  const uint32_t variant = ((effects & kSpecular) ? 1u : 0u) | ((effects & kChecker) ? 2u : 0u) |
                           ((effects & kShadows) ? 4u : 0u) |
                           (setup.specular == SpecularModel::Blinn ? 8u : 0u) |
                           (setup.math == MathMode::Fast ? 16u : 0u);
  HWY_DYNAMIC_DISPATCH(shadeBatchTarget)(setup, batch, variant);
}

namespace {
int64_t forcedTarget = 0;  // 0: none (best supported)

// The CPU's targets that this file was compiled for, best first (lowest bit first). Read
// once, before any forceSimdTarget mocks SupportedTargets().
const std::vector<int64_t>& compiledSupported() {
  static const std::vector<int64_t> targets = [] {
    std::vector<int64_t> out;
    for (int64_t t = hwy::SupportedTargets() & HWY_TARGETS; t != 0; t &= t - 1)
      out.push_back(t & ~(t - 1));
    return out;
  }();
  return targets;
}
}  // namespace

std::vector<std::string> simdTargets() {
  std::vector<std::string> names;
  for (int64_t t : compiledSupported()) names.emplace_back(hwy::TargetName(t));
  return names;
}

bool forceSimdTarget(const std::string& name) {
  if (name.empty()) {
    forcedTarget = 0;
    hwy::SetSupportedTargetsForTest(0);
    return true;
  }
  for (int64_t t : compiledSupported())
    if (name == hwy::TargetName(t)) {
      forcedTarget = t;
      hwy::SetSupportedTargetsForTest(t);
      return true;
    }
  return false;
}

std::string currentSimdTarget() {
  const std::vector<int64_t>& all = compiledSupported();
  if (forcedTarget) return hwy::TargetName(forcedTarget);
  return all.empty() ? "SCALAR" : hwy::TargetName(all.front());
}

int simdLanes() { return HWY_DYNAMIC_DISPATCH(lanesTarget)(); }

}  // namespace tegel
#endif  // HWY_ONCE
