/* Fuzz harness of a generated controller (built by tests/test_fuzz.py, with ASan/UBSan or for
 * valgrind). Usage: fuzz CALLS SEED. Drives NNBS_STEP at least CALLS times with in-region,
 * adversarial (NaN, +-Inf, huge, denormal, signed-zero entries) and random-bit x and r, and with
 * corrupted weight vectors, and checks after every call (README, Embedded C):
 *   - code is 0, -1 (input not finite) or -2 (result not finite); -1 exactly when x or r has a
 *     non-finite entry;
 *   - x and r are not written;
 *   - code < 0: the weights are bit-identical to before (memcmp) and u is the last good command
 *     (zeros after init), bit for bit;
 *   - code 0: u and the new weights are finite;
 *   - in-region input with sane weights (finite, |w| <= SANE_WEIGHT) gives code 0 (so valid input
 *     after a rejected call is accepted again);
 *   - non-finite stored weights give a negative code on every call (the designed behaviour: the
 *     controller stays on its last good command until init), and init recovers (code 0 next).
 * Buffers are heap blocks of exactly their size, so ASan/valgrind see any access outside them,
 * and the state is not zeroed before init, so valgrind sees any read of uninitialised memory.
 * Prints one summary line and PASS, or the first failure and FAIL (exit status 1). */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include NNBS_HEADER

#define SANE_WEIGHT 1e6
#define N_SPECIAL 16

#if NNBS_REAL_SIZE == 8
typedef unsigned long long bits_t;
#define HUGE_REAL 1e300
#define TINY_DENORMAL 4.9406564584124654e-324
#define MIN_NORMAL DBL_MIN
#define MAX_REAL DBL_MAX
#else
typedef unsigned int bits_t;
#define HUGE_REAL 1e38f
#define TINY_DENORMAL 1.40129846e-45f
#define MIN_NORMAL FLT_MIN
#define MAX_REAL FLT_MAX
#endif

static unsigned long long rng_state;

static unsigned long long next_u64(void) { /* splitmix64 */
  unsigned long long z = (rng_state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

static double uniform(double lo, double hi) {
  return lo + (hi - lo) * (double)(next_u64() >> 11) / 9007199254740992.0;
}

static int below(int n) { return (int)(next_u64() % (unsigned long long)n); }

static nnbs_real special(void) {
  nnbs_real s[N_SPECIAL];
  s[0] = (nnbs_real)NAN; s[1] = -(nnbs_real)NAN; s[2] = (nnbs_real)INFINITY;
  s[3] = -(nnbs_real)INFINITY; s[4] = HUGE_REAL; s[5] = -HUGE_REAL; s[6] = MAX_REAL;
  s[7] = -MAX_REAL; s[8] = MIN_NORMAL; s[9] = MIN_NORMAL / 4; s[10] = TINY_DENORMAL;
  s[11] = -TINY_DENORMAL; s[12] = (nnbs_real)0.0; s[13] = -(nnbs_real)0.0;
  s[14] = (nnbs_real)1e-30; s[15] = -(nnbs_real)1e30;
  return s[below(N_SPECIAL)];
}

static nnbs_real random_bits(void) {
  bits_t b = (bits_t)next_u64();
  nnbs_real v;
  memcpy(&v, &b, sizeof v);
  return v;
}

static int all_finite(const nnbs_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
  return 1;
}

static int sane(const nnbs_real *w) {
  int i;
  for (i = 0; i < NNBS_NW; ++i) if (!isfinite(w[i]) || fabs((double)w[i]) > SANE_WEIGHT) return 0;
  return 1;
}

static void in_region(nnbs_real *x, nnbs_real *r) {
  int i;
  for (i = 0; i < NNBS_NX; ++i) x[i] = (nnbs_real)uniform(-2.0, 2.0);
  for (i = 0; i < NNBS_NR; ++i) r[i] = (nnbs_real)uniform(-1.0, 1.0);
}

/* Episode kinds. */
enum { VALID, SPECIAL_INPUT, RANDOM_BITS, CORRUPT_WEIGHTS, N_KINDS };

typedef struct {
  NNBS_STATE *s;
  nnbs_real *x, *r, *u, *w_before, *x_before, *r_before, *u_good;
  long calls, ok, e_input, e_result, stuck_episodes, recoveries;
} fuzz_t;

static void do_init(fuzz_t *f) {
  NNBS_INIT(f->s);
  memset(f->u_good, 0, NNBS_NU * sizeof(nnbs_real));
}

#define FAIL(msg) do { printf("call %ld: %s (code %d)\nFAIL\n", f->calls, msg, code); exit(1); } while (0)

/* One step with every check of the header comment; returns the code. */
static int checked_step(fuzz_t *f) {
  int code, inputs_finite = all_finite(f->x, NNBS_NX) && all_finite(f->r, NNBS_NR);
  int weights_finite = all_finite(f->s->w, NNBS_NW);
  memcpy(f->w_before, f->s->w, NNBS_NW * sizeof(nnbs_real));
  memcpy(f->x_before, f->x, NNBS_NX * sizeof(nnbs_real));
  memcpy(f->r_before, f->r, NNBS_NR * sizeof(nnbs_real));
  code = NNBS_STEP(f->s, f->x, f->r, f->u);
  ++f->calls;
  if (code != 0 && code != -1 && code != -2) FAIL("unexpected return code");
  if ((code == -1) != !inputs_finite) FAIL("code -1 must mean exactly: x or r not finite");
  if (memcmp(f->x_before, f->x, NNBS_NX * sizeof(nnbs_real)) ||
      memcmp(f->r_before, f->r, NNBS_NR * sizeof(nnbs_real))) FAIL("x or r was written");
  if (code < 0) {
    if (memcmp(f->w_before, f->s->w, NNBS_NW * sizeof(nnbs_real))) FAIL("rejected call changed the weights");
    if (memcmp(f->u_good, f->u, NNBS_NU * sizeof(nnbs_real))) FAIL("rejected call: u is not the last good command");
    if (code == -1) ++f->e_input; else ++f->e_result;
    return code;
  }
  if (!all_finite(f->u, NNBS_NU) || !all_finite(f->s->w, NNBS_NW)) FAIL("code 0 with non-finite u or weights");
  if (!weights_finite) FAIL("code 0 from non-finite stored weights");
  memcpy(f->u_good, f->u, NNBS_NU * sizeof(nnbs_real));
  ++f->ok;
  return code;
}

static void require_ok_if_sane(fuzz_t *f, int code, int was_sane) {
  if (was_sane && code != 0) FAIL("in-region input with sane weights rejected");
}

static void episode(fuzz_t *f, int kind) {
  int k, i, code, len = 1 + below(40);
  if (kind == CORRUPT_WEIGHTS) {
    int n = 1 + below(4);
    for (k = 0; k < n; ++k) f->s->w[below(NNBS_NW)] = below(4) ? special() : random_bits();
  }
  for (k = 0; k < len; ++k) {
    int was_sane = sane(f->s->w), was_finite = all_finite(f->s->w, NNBS_NW);
    in_region(f->x, f->r);
    if (kind == SPECIAL_INPUT) {
      int n = 1 + below(3);
      for (i = 0; i < n; ++i) {
        int j = below(NNBS_NX + NNBS_NR);
        if (j < NNBS_NX) f->x[j] = special(); else f->r[j - NNBS_NX] = special();
      }
    } else if (kind == RANDOM_BITS) {
      for (i = 0; i < NNBS_NX; ++i) f->x[i] = random_bits();
      for (i = 0; i < NNBS_NR; ++i) f->r[i] = random_bits();
    }
    code = checked_step(f);
    if (kind == VALID || kind == CORRUPT_WEIGHTS) require_ok_if_sane(f, code, was_sane);
    if (!was_finite && code == 0) FAIL("non-finite weights accepted");
  }
  /* Valid input resumes: accepted at once while the weights are sane. */
  in_region(f->x, f->r);
  { int was_sane = sane(f->s->w); code = checked_step(f); require_ok_if_sane(f, code, was_sane); }
  if (!sane(f->s->w)) {            /* stuck (or far out): only init recovers */
    f->stuck_episodes += !all_finite(f->s->w, NNBS_NW);
    do_init(f);
    in_region(f->x, f->r);
    code = checked_step(f);
    if (code != 0) FAIL("init did not recover the controller");
    ++f->recoveries;
  }
}

int main(int argc, char **argv) {
  fuzz_t f;
  long target = argc > 1 ? atol(argv[1]) : 100000;
  rng_state = argc > 2 ? strtoull(argv[2], NULL, 10) : 1;
  memset(&f, 0, sizeof f);
  f.s = (NNBS_STATE *)malloc(sizeof(NNBS_STATE));
  f.x = (nnbs_real *)malloc(NNBS_NX * sizeof(nnbs_real));
  f.r = (nnbs_real *)malloc(NNBS_NR * sizeof(nnbs_real));
  f.u = (nnbs_real *)malloc(NNBS_NU * sizeof(nnbs_real));
  f.w_before = (nnbs_real *)malloc(NNBS_NW * sizeof(nnbs_real));
  f.x_before = (nnbs_real *)malloc(NNBS_NX * sizeof(nnbs_real));
  f.r_before = (nnbs_real *)malloc(NNBS_NR * sizeof(nnbs_real));
  f.u_good = (nnbs_real *)malloc(NNBS_NU * sizeof(nnbs_real));
  if (!f.s || !f.x || !f.r || !f.u || !f.w_before || !f.x_before || !f.r_before || !f.u_good) {
    printf("out of memory\nFAIL\n");
    return 1;
  }
  do_init(&f);
  while (f.calls < target) episode(&f, below(N_KINDS));
  printf("calls %ld ok %ld input_rejected %ld result_rejected %ld stuck_episodes %ld init_recoveries %ld\n",
         f.calls, f.ok, f.e_input, f.e_result, f.stuck_episodes, f.recoveries);
  free(f.s); free(f.x); free(f.r); free(f.u); free(f.w_before); free(f.x_before); free(f.r_before);
  free(f.u_good);
  printf("PASS\n");
  return 0;
}
