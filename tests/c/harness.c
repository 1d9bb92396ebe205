/* Golden-array and two-instance test of a generated controller (built by tests/test_codegen.py).
 * golden.h (written by the test) holds NNBS_GOLDEN cases of x, r, w (inputs) and the numpy
 * reference's u and w_next, and NNBS_TOL, the allowed normwise relative error. */
#include <math.h>
#include <stdio.h>
#include NNBS_HEADER
#include "golden.h"

static double rel_err(const nnbs_real *a, const double *b, int n) {
  double num = 0.0, den = 1e-300;
  int i;
  for (i = 0; i < n; ++i) {
    if (fabs((double)a[i] - b[i]) > num) num = fabs((double)a[i] - b[i]);
    if (fabs(b[i]) > den) den = fabs(b[i]);
  }
  return num / den;
}

static int golden(void) {
  static NNBS_STATE s;
  nnbs_real x[NNBS_NX], r[NNBS_NR], u[NNBS_NU];
  int k, i, fails = 0;
  for (k = 0; k < NNBS_GOLDEN; ++k) {
    for (i = 0; i < NNBS_NX; ++i) x[i] = (nnbs_real)golden_x[k][i];
    for (i = 0; i < NNBS_NR; ++i) r[i] = (nnbs_real)golden_r[k][i];
    for (i = 0; i < NNBS_NW; ++i) s.w[i] = (nnbs_real)golden_w[k][i];
    if (NNBS_STEP(&s, x, r, u) != 0 || rel_err(u, golden_u[k], NNBS_NU) > NNBS_TOL ||
        rel_err(s.w, golden_w_next[k], NNBS_NW) > NNBS_TOL) {
      printf("golden case %d failed\n", k);
      ++fails;
    }
  }
  return fails;
}

/* A and B stepped interleaved with different inputs; A must equal a lone instance C. */
static int two_instances(void) {
  static NNBS_STATE a, b, c;
  nnbs_real x[NNBS_NX], xb[NNBS_NX], r[NNBS_NR], u[NNBS_NU], ub[NNBS_NU], uc[NNBS_NU];
  int k, i;
  NNBS_INIT(&a);
  NNBS_INIT(&b);
  NNBS_INIT(&c);
  for (k = 0; k < NNBS_GOLDEN; ++k) {
    for (i = 0; i < NNBS_NX; ++i) { x[i] = (nnbs_real)golden_x[k][i]; xb[i] = -x[i] / 2; }
    for (i = 0; i < NNBS_NR; ++i) r[i] = (nnbs_real)golden_r[k][i];
    NNBS_STEP(&a, x, r, u);
    NNBS_STEP(&b, xb, r, ub);
    NNBS_STEP(&c, x, r, uc);
    for (i = 0; i < NNBS_NU; ++i) if (u[i] != uc[i]) { printf("instances interfere (u)\n"); return 1; }
  }
  for (i = 0; i < NNBS_NW; ++i) if (a.w[i] != c.w[i]) { printf("instances interfere (w)\n"); return 1; }
  return 0;
}

int main(void) {
  int fails = golden() + two_instances();
  printf(fails ? "FAIL\n" : "PASS\n");
  return fails != 0;
}
