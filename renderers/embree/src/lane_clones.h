// Runtime dispatch of the initial pass's lane loops: GCC builds each function marked
// VR_LANE_CLONES for AVX-512, AVX2 and baseline x86-64 and picks one when the binary loads
// (an ifunc on the CPU's features), so the binary still runs on any x86-64 CPU while this one
// gets 8- and 16-wide lanes (and vpmulld for pcg4d, which SSE2 lacks). The values do not change:
// the files that use it are built with -ffp-contract=off (no FMA contraction in any clone), and
// sqrt and division are correctly rounded in every lane width.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define VR_LANE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define VR_LANE_CLONES
#endif

// A helper of a cloned function, inlined into each clone so that it runs on the clone's lanes
// (a call would go to the one baseline copy).
#define VR_LANE_INLINE inline __attribute__((always_inline))
