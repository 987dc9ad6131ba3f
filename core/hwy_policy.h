// Highway target policy of every SIMD translation unit (the files that compile themselves
// once per target through hwy/foreach_target.h and dispatch with HWY_DYNAMIC_DISPATCH).
// Include it first, before any Highway header: Highway reads these macros when
// hwy/detect_targets.h is first included, and a translation unit that saw other values would
// compile another set of targets than its neighbours.
//
// Policy: every x86 target Highway can reach (SSSE3, SSE4, AVX2, AVX3 and the one-lane
// scalar fallback), except AVX3_DL. AVX3_DL (Ice Lake and later) would compile the same
// float code a second time as AVX3 for no gain; Highway 1.0.3 only builds it on request
// (HWY_WANT_AVX3_DL), so this is a guard against that request and against later Highway
// versions that build it by default. The tests that force each target in turn
// (forceSimdTarget, core/shading.h) list the targets this policy compiles.
//
// A value given on the compiler's command line (-DHWY_DISABLED_TARGETS=...) wins, for
// experiments; it must then be given to every translation unit.
#ifndef TEGEL_CORE_HWY_POLICY_H_
#define TEGEL_CORE_HWY_POLICY_H_

#ifdef HWY_TARGETS  // defined by hwy/detect_targets.h, which reads the policy
#error "core/hwy_policy.h must be included before any Highway header"
#endif

#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_AVX3_DL
#endif

#endif  // TEGEL_CORE_HWY_POLICY_H_
