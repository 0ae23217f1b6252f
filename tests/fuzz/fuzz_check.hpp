#pragma once
// Invariant checks for the fuzz targets: a violated invariant aborts, which libFuzzer reports as a
// crash and saves the input that caused it.
#include <cstdio>
#include <cstdlib>

#define EXC_FUZZ_CHECK(condition)                                                                  \
  do {                                                                                             \
    if (!(condition)) {                                                                            \
      std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #condition, __FILE__, __LINE__); \
      std::abort();                                                                                \
    }                                                                                              \
  } while (false)
