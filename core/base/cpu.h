// What the CPU this process runs on can execute, for the loops built for an x86-64
// micro-architecture level (-march=x86-64-v3 or -v4): the compiler may use any instruction of the
// level in such a file, not only the loops' own, so a loop is chosen only where the CPU has all
// of the level that GCC and clang can ask about.
#ifndef ASTROCONV_CORE_BASE_CPU_H_
#define ASTROCONV_CORE_BASE_CPU_H_

namespace astroconv {

// x86-64-v3: AVX2, FMA, BMI1/2 (and the SSE levels and POPCNT below them).
inline bool CpuHasX86_64V3() {
#if defined(__x86_64__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
         __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
#else
  return false;
#endif
}

// x86-64-v4: x86-64-v3 and AVX-512 F, BW, DQ, VL, CD.
inline bool CpuHasX86_64V4() {
#if defined(__x86_64__)
  return CpuHasX86_64V3() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512cd");
#else
  return false;
#endif
}

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_CPU_H_
