/// @file Clones.h
/// @brief VDBHATCH_HOT_CLONES: a hot function compiled twice on x86-64, for the baseline and
/// for x86-64-v3 (AVX2 and FMA), the loader picking what the CPU runs. The AVX2 clone fuses
/// multiplies and adds, so the two may differ in the last bit: output is the same for any
/// thread count on one machine, not between a CPU with AVX2 and one without.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define VDBHATCH_HOT_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define VDBHATCH_HOT_CLONES
#endif
