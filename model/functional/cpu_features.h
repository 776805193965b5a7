// What the CPU running this process can do, read at run time (the project is
// compiled for the baseline x86-64; kernels with an ISA-specific path ask here).
#pragma once

namespace wtmvs::model {

// Whether the CPU has AVX2 (false off x86).
inline bool CpuHasAvx2() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

// Whether the CPU has AVX2 and FMA (false off x86).
inline bool CpuHasAvx2Fma() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = CpuHasAvx2() && __builtin_cpu_supports("fma");
  return has;
#else
  return false;
#endif
}

// Whether the CPU has AVX-512 F besides AVX2 and FMA (false off x86).
inline bool CpuHasAvx512F() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = CpuHasAvx2Fma() && __builtin_cpu_supports("avx512f");
  return has;
#else
  return false;
#endif
}

}  // namespace wtmvs::model
