/* fmax.c: the casadi_fmax body that nnbs.codegen.csource.inline_fmax writes (included from
 * casadi_fmax.h, which the test writes) equals C99 fmax for every pair of special values.
 * Exit 0: all equal; 1: a pair differs (printed). */
#include <math.h>
#include <stdio.h>
#define casadi_real double
#include "casadi_fmax.h"

int main(void) {
  const double v[] = {0.0, -0.0, 1.0, -2.5, INFINITY, -INFINITY, NAN, 1e-12};
  int i, j, bad = 0;
  for (i = 0; i < 8; ++i) {
    for (j = 0; j < 8; ++j) {
      double a = casadi_fmax(v[i], v[j]), b = fmax(v[i], v[j]);
      if (!(a == b || (isnan(a) && isnan(b)))) {
        printf("%g %g\n", v[i], v[j]);
        bad = 1;
      }
    }
  }
  return bad;
}
