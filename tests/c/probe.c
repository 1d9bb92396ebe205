/* probe.c: a tiny library for the tests of nnbs.codegen.native (compiler runs, stamp cache,
 * loading and releasing). NNBS_PROBE_WARN adds an unused variable (a warning under -Wall);
 * NNBS_PROBE_OFFSET changes the result (another build of the same source). */
#ifndef NNBS_PROBE_OFFSET
#define NNBS_PROBE_OFFSET 0
#endif

double nnbs_probe_axpy(double a, double x, double y);

double nnbs_probe_axpy(double a, double x, double y) {
#ifdef NNBS_PROBE_WARN
  int unused;
#endif
  return a * x + y + NNBS_PROBE_OFFSET;
}
