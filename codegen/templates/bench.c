/* ns per step of a generated controller (host timing harness of nnbs codegen; not for firmware).
 * Compile with -D_POSIX_C_SOURCE=199309L and the NNBS_* macros of codegen.build.harness_defines. */
#include <stdio.h>
#include <time.h>
#include NNBS_HEADER

#define NNBS_BENCH_INPUTS 64

int main(int argc, char **argv) {
  static NNBS_STATE s;
  static nnbs_real x[NNBS_BENCH_INPUTS][NNBS_NX], r[NNBS_BENCH_INPUTS][NNBS_NR];
  nnbs_real u[NNBS_NU];
  unsigned long seed = 12345u, k, steps = 200000u, failures = 0u;
  struct timespec t0, t1;
  int i, j;
  double ns;
  if (argc > 1) sscanf(argv[1], "%lu", &steps);
  for (i = 0; i < NNBS_BENCH_INPUTS; ++i) {         /* inputs in [-1, 1] from an LCG */
    for (j = 0; j < NNBS_NX; ++j) {
      seed = seed * 1103515245u + 12345u;
      x[i][j] = (nnbs_real)((double)((seed >> 8) % 2001u) / 1000.0 - 1.0);
    }
    for (j = 0; j < NNBS_NR; ++j) r[i][j] = x[i][j] / 2;
  }
  NNBS_INIT(&s);
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (k = 0; k < steps; ++k) {
    if ((k & 4095u) == 0u) NNBS_INIT(&s);              /* keep the weights bounded */
    failures += NNBS_STEP(&s, x[k % NNBS_BENCH_INPUTS], r[k % NNBS_BENCH_INPUTS], u) != 0;
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)steps;
  printf("%.1f %lu %g\n", ns, failures, (double)u[0]);
  return 0;
}
