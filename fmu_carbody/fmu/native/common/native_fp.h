/* Floating-point contract of the native FMU sources (docs/design.md §7.3).
 *
 * No fused multiply-add contraction: a*b + c is rounded twice on every platform, so x86_64
 * and aarch64 builds compute the same bits. The build also passes -ffp-contract=off; this
 * pragma keeps the rule when the FMU's sources are compiled by another tool. */
#ifndef NATIVE_FP_H
#define NATIVE_FP_H

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#endif

#endif
