#include "dvio/frontend/cpu_features.h"

namespace dvio {

bool CpuHasAvx2() {
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

}  // namespace dvio
