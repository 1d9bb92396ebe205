/* ns per controller step of a generated controller (the nnbs C API) and its exp floor, timed in the
 * same binary: the one host timing harness of nnbs (nnbs.codegen.targets.harness_timings, nnbs bench).
 * Not for firmware.
 *
 * Build (nnbs.codegen.targets.harness_timings does this, with nnbs.codegen.build.harness_defines):
 *   cc -std=c99 -O2 -D_POSIX_C_SOURCE=199309L -DNNBS_HEADER='"nnbs_quadrotor.h"'
 *      -DNNBS_STATE=nnbs_quadrotor_state -DNNBS_INIT=nnbs_quadrotor_init
 *      -DNNBS_STEP=nnbs_quadrotor_step -DNNBS_NX=8 -DNNBS_NR=4 -DNNBS_NU=4
 *      bench_harness.c nnbs_quadrotor*.c -lm
 * Run: ./harness STEPS EXP_PER_STEP  ->  prints "step_ns floor_ns failures checksum".
 * The floor: EXP_PER_STEP calls of exp (expf for float) per step on arguments in [-2, 0], the
 * range of the Gaussian exponents, in a loop of the same length. */
#include <math.h>
#include <stdio.h>
#include <time.h>
#include NNBS_HEADER

#define INPUTS 64

static double seconds(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
  static NNBS_STATE s;
  static nnbs_real x[INPUTS][NNBS_NX], r[INPUTS][NNBS_NR];
  nnbs_real u[NNBS_NU];
  volatile nnbs_real sink = 0;
  nnbs_real acc = 0, arg;
  unsigned long seed = 12345u, k, steps = 200000u, n_exp = 36u, e, failures = 0u;
  double t0, step_ns, floor_ns;
  int i, j;
  if (argc > 1) sscanf(argv[1], "%lu", &steps);
  if (argc > 2) sscanf(argv[2], "%lu", &n_exp);
  for (i = 0; i < INPUTS; ++i) { /* states in [-1, 1] from an LCG, references half of them */
    for (j = 0; j < NNBS_NX; ++j) {
      seed = seed * 1103515245u + 12345u;
      x[i][j] = (nnbs_real)((double)((seed >> 8) % 2001u) / 1000.0 - 1.0);
    }
    for (j = 0; j < NNBS_NR; ++j) r[i][j] = x[i][j] / 2;
  }
  NNBS_INIT(&s);
  t0 = seconds();
  for (k = 0; k < steps; ++k) {
    if ((k & 4095u) == 0u) NNBS_INIT(&s); /* keep the weights bounded */
    failures += NNBS_STEP(&s, x[k % INPUTS], r[k % INPUTS], u) != 0;
  }
  step_ns = (seconds() - t0) * 1e9 / (double)steps;
  sink = u[0];
  t0 = seconds();
  for (k = 0; k < steps; ++k) {
    arg = -(nnbs_real)(k % 1024u) * (nnbs_real)(2.0 / 1024.0);
    for (e = 0; e < n_exp; ++e) {
      acc += (sizeof(nnbs_real) == 4) ? expf((float)arg) : exp((double)arg);
      arg *= (nnbs_real)0.999;
    }
  }
  floor_ns = (seconds() - t0) * 1e9 / (double)steps;
  sink += acc;
  printf("%.2f %.2f %lu %g\n", step_ns, floor_ns, failures, (double)sink);
  return 0;
}
