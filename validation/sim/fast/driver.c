/* C driver of the compiled fast path: appended to CasADi's code of the one-sample function
   ENTRY(s, e, p[, n]) -> (s_next, y) (see validation/sim/fast/horizon.py); ENTRY is replaced by
   its name. nnbs_fast_batch keeps every sample's outputs; nnbs_fast_metrics keeps only the
   metrics of each run (validation/sim/metrics.py computed on the fly, same operations). */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct nnbs_fast_job nnbs_fast_job;
typedef int (*nnbs_fast_run_fn)(const nnbs_fast_job *job, int i, const casadi_real **arg,
                                casadi_real **res, casadi_int *iw, casadi_real *w, casadi_real *s);

struct nnbs_fast_job {
  int runs, threads, N, d, ns, np, ny, ne, nn, status;
  const casadi_real *s0, *p, *e, *noise;      /* noise: runs x (N + 1) x nn, or unused (nn = 0) */
  casadi_real *s_blocks, *y;                  /* nnbs_fast_batch */
  nnbs_fast_run_fn run;
  size_t scratch;                             /* extra work doubles per thread */
  /* nnbs_fast_metrics: layout[] = {nx, nr, nu, nsteps, x_off, r_off, u_off, g_off, k_window,
     nw, out_state[0..nr-1]}; metrics: runs x (2 + 2 nr + nu + nsteps); d: samples per weight
     snapshot of a full run (its weights are checked for finiteness at those samples) */
  const int *layout;
  const casadi_real *g_min;
  casadi_real bound, *metrics;
};

static void nnbs_fast_args(const nnbs_fast_job *job, int i, int k, const casadi_real **arg,
                           const casadi_real *cur, const casadi_real *p) {
  arg[0] = cur; arg[1] = job->e + (size_t)k * job->ne; arg[2] = p;
  if (job->nn) arg[3] = job->noise + ((size_t)i * (size_t)(job->N + 1) + (size_t)k) * job->nn;
}

static int nnbs_fast_run(const nnbs_fast_job *job, int i, const casadi_real **arg, casadi_real **res,
                         casadi_int *iw, casadi_real *w, casadi_real *s) {
  const int N = job->N, d = job->d, ns = job->ns, ny = job->ny;
  casadi_real *cur = s, *next = s + ns, *swap, *y = job->y + (size_t)i * (size_t)(N + 1) * ny;
  casadi_real *blocks = job->s_blocks + (size_t)i * (size_t)(N / d + 1) * ns;
  const casadi_real *p = job->p + (size_t)i * job->np;
  int k;
  memcpy(cur, job->s0 + (size_t)i * ns, sizeof(casadi_real) * ns);
  memcpy(blocks, cur, sizeof(casadi_real) * ns);
  for (k = 0; k < N; ++k) {
    nnbs_fast_args(job, i, k, arg, cur, p); res[0] = next; res[1] = y + (size_t)k * ny;
    if (ENTRY(arg, res, iw, w, 0)) return 1;
    swap = cur; cur = next; next = swap;
    if ((k + 1) % d == 0) memcpy(blocks + (size_t)((k + 1) / d) * ns, cur, sizeof(casadi_real) * ns);
  }
  nnbs_fast_args(job, i, N, arg, cur, p); res[0] = next; res[1] = y + (size_t)N * ny;
  return ENTRY(arg, res, iw, w, 0);
}

/* numpy's pairwise summation of a contiguous float64 array (np.sum, hence np.mean), so the
   RMSE equals numpy's bit for bit */
static casadi_real nnbs_pairwise_sum(const casadi_real *a, long n) {
  long i, n2;
  casadi_real r[8], res;
  if (n < 8) {
    res = 0.;
    for (i = 0; i < n; ++i) res += a[i];
    return res;
  }
  if (n <= 128) {
    for (i = 0; i < 8; ++i) r[i] = a[i];
    for (i = 8; i < n - (n % 8); i += 8) {
      r[0] += a[i]; r[1] += a[i + 1]; r[2] += a[i + 2]; r[3] += a[i + 3];
      r[4] += a[i + 4]; r[5] += a[i + 5]; r[6] += a[i + 6]; r[7] += a[i + 7];
    }
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  n2 = n / 2;
  n2 -= n2 % 8;
  return nnbs_pairwise_sum(a, n2) + nnbs_pairwise_sum(a + n2, n - n2);
}

/* max with numpy's NaN propagation */
static casadi_real nnbs_max(casadi_real m, casadi_real v) { return (m != m || !(v <= m)) ? (m != m ? m : v) : m; }

static int nnbs_all_finite(const casadi_real *a, int n) {
  int j;
  for (j = 0; j < n; ++j) if (!isfinite(a[j])) return 0;
  return 1;
}

static int nnbs_fast_run_metrics(const nnbs_fast_job *job, int i, const casadi_real **arg,
                                 casadi_real **res, casadi_int *iw, casadi_real *w, casadi_real *s) {
  const int *L = job->layout;
  const int N = job->N, ns = job->ns, nx = L[0], nr = L[1], nu = L[2], nsteps = L[3];
  const int x_off = L[4], r_off = L[5], u_off = L[6], g_off = L[7], kw = L[8], nw = L[9];
  const int *out_state = L + 10;
  const long nwin = (long)N + 1 - kw;
  casadi_real *cur = s, *next = s + ns, *swap, *y = s + 2 * ns, *sq = y + job->ny;
  casadi_real *m = job->metrics + (size_t)i * (size_t)(2 + 2 * nr + nu + nsteps);
  casadi_real *rmse = m + 2, *emax = rmse + nr, *peak = emax + nr, *floor = peak + nu;
  const casadi_real *p = job->p + (size_t)i * job->np;
  int k, j, bad = 0;
  memset(m, 0, sizeof(casadi_real) * (size_t)(2 + 2 * nr + nu + nsteps));
  for (j = 0; j < nu; ++j) peak[j] = -1.0;                   /* no finite |u| yet */
  memcpy(cur, job->s0 + (size_t)i * ns, sizeof(casadi_real) * ns);
  for (k = 0; k <= N; ++k) {
    nnbs_fast_args(job, i, k, arg, cur, p); res[0] = next; res[1] = y;
    if (ENTRY(arg, res, iw, w, 0)) return 1;
    /* validation/sim/results.py first_failure: a finite state beyond the bound ("diverged", 1)
       wins over a non-finite value ("non-finite", 2) at the same sample; the weights are
       checked at the samples a full run keeps them (every d) */
    if (nnbs_all_finite(y + x_off, nx)) {
      for (j = 0; j < nx; ++j) if (fabs(y[x_off + j]) > job->bound) bad = 1;
    }
    if (!bad && (!nnbs_all_finite(y, job->ny) || (k % job->d == 0 && !nnbs_all_finite(cur + nx, nw)))) bad = 2;
    for (j = 0; j < nu; ++j) if (isfinite(y[u_off + j])) peak[j] = nnbs_max(peak[j], fabs(y[u_off + j]));
    for (j = 0; j < nsteps; ++j) if (y[g_off + j] <= job->g_min[j]) floor[j] += 1.0;
    if (k >= kw) {
      for (j = 0; j < nr; ++j) {
        casadi_real err = y[x_off + out_state[j]] - y[r_off + j];
        sq[(size_t)j * (size_t)(N + 1) + (size_t)(k - kw)] = err * err;
        emax[j] = nnbs_max(emax[j], fabs(err));
      }
    }
    if (bad) break;
    swap = cur; cur = next; next = swap;
  }
  m[0] = bad ? (casadi_real)k : -1.0;
  m[1] = (casadi_real)bad;
  for (j = 0; j < nu; ++j) if (peak[j] < 0) peak[j] = NAN;
  for (j = 0; j < nsteps; ++j) floor[j] /= (casadi_real)(bad ? k + 1 : N + 1);
  for (j = 0; j < nr; ++j) {
    if (bad || nwin <= 0) { rmse[j] = NAN; emax[j] = NAN; }
    else rmse[j] = sqrt(nnbs_pairwise_sum(sq + (size_t)j * (size_t)(N + 1), nwin) / (casadi_real)nwin);
  }
  return 0;
}

static void *nnbs_fast_worker(void *p) {
  nnbs_fast_job *job = (nnbs_fast_job *)((void **)p)[0];
  int tid = (int)(size_t)((void **)p)[1], i, status = 0;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real **arg; casadi_real **res, *w, *s; casadi_int *iw;
  ENTRY_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = malloc(sizeof(*arg) * (sz_arg + 1)); res = malloc(sizeof(*res) * (sz_res + 1));
  iw = malloc(sizeof(*iw) * (sz_iw + 1)); w = malloc(sizeof(*w) * (sz_w + 2 * job->ns + job->scratch));
  if (!arg || !res || !iw || !w) status = 2;
  s = w ? w + sz_w : 0;
  for (i = tid; !status && i < job->runs; i += job->threads) status = job->run(job, i, arg, res, iw, w, s);
  free((void *)arg); free(res); free(iw); free(w);
  if (status) job->status = status;
  return 0;
}

static int nnbs_fast_pool(nnbs_fast_job *job, int threads) {
  pthread_t pool[64];
  void *ctx[64][2];
  int k, started = 0;
  job->status = 0;
  if (threads < 1) threads = 1;
  if (threads > 64) threads = 64;
  if (threads > job->runs) threads = job->runs > 0 ? job->runs : 1;
  job->threads = threads;
  for (k = 0; k < threads; ++k) { ctx[k][0] = job; ctx[k][1] = (void *)(size_t)k; }
  for (k = 1; k < threads; ++k) {
    if (pthread_create(&pool[k], 0, nnbs_fast_worker, ctx[k]) == 0) ++started;
    else { job->status = 3; break; }
  }
  nnbs_fast_worker(ctx[0]);
  for (k = 1; k <= started; ++k) pthread_join(pool[k], 0);
  return job->status;
}

int nnbs_fast_batch(int runs, int threads, const casadi_real *s0, const casadi_real *p, int np,
                    const casadi_real *e, int ne, const casadi_real *noise, int nn, int N, int d,
                    int ns, int ny, casadi_real *s_blocks, casadi_real *y) {
  nnbs_fast_job job;
  memset(&job, 0, sizeof(job));
  job.runs = runs; job.N = N; job.d = d; job.ns = ns; job.ny = ny; job.ne = ne; job.nn = nn;
  job.np = np; job.s0 = s0; job.p = p; job.e = e; job.noise = noise; job.s_blocks = s_blocks;
  job.y = y; job.run = nnbs_fast_run;
  return nnbs_fast_pool(&job, threads);
}

int nnbs_fast_metrics(int runs, int threads, const casadi_real *s0, const casadi_real *p, int np,
                      const casadi_real *e, int ne, const casadi_real *noise, int nn, int N, int ns,
                      int ny, int d, const int *layout, const casadi_real *g_min,
                      casadi_real bound, casadi_real *metrics) {
  nnbs_fast_job job;
  memset(&job, 0, sizeof(job));
  job.runs = runs; job.N = N; job.d = d; job.ns = ns; job.ny = ny; job.ne = ne; job.nn = nn;
  job.np = np; job.s0 = s0; job.p = p; job.e = e; job.noise = noise; job.run = nnbs_fast_run_metrics;
  job.layout = layout; job.g_min = g_min; job.bound = bound; job.metrics = metrics;
  job.scratch = (size_t)ny + (size_t)layout[1] * (size_t)(N + 1);
  return nnbs_fast_pool(&job, threads);
}
