// WMR_STEP_CLONES: a control-step definition compiled twice on x86-64 with GCC, for the baseline ISA and
// for x86-64-v3 (AVX2), and picked once at load time from the CPU (GNU ifunc; `target_clones`). What the
// second copy saves is register traffic, not arithmetic: the VEX encoding's three-operand forms need no
// `movapd` copy before each destructive SSE operation, and the Eigen vectors the step keeps live across
// its libm calls (tanh's expm1, sincos) are spilled with fewer instructions. The arithmetic is the same
// source operations in the same order in both copies: no contraction (-ffp-contract=off, cmake/WmrFlags.cmake),
// no reassociation, and Eigen's packets are the translation unit's (SSE2, 16-byte) in both, so the two
// copies give the same results bit for bit (bench/engine_ratio.py and the scenario tests compare logs byte
// for byte). Empty elsewhere (aarch64, clang): one copy.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__gnu_linux__)
#define WMR_STEP_CLONES __attribute__((target_clones("default", "arch=x86-64-v3")))
#else
#define WMR_STEP_CLONES
#endif
