// Run-time CPU features for the hand-written SIMD kernels (frontend/pattern_energy.cc,
// coarse_tracker.cc, photometric_ba.cc: `__attribute__((target("avx2")))` functions chosen
// at run time, with portable code paths that give the same bits). One check for all of them.
#pragma once

namespace dvio {

// True when this CPU executes AVX2 (asked once, then cached); false where the kernels are not
// compiled (not GCC/clang on x86-64).
bool CpuHasAvx2();

}  // namespace dvio
