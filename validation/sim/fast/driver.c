/* C driver of the compiled fast path: appended to CasADi's code of the one-sample function
   ENTRY(s, e, p) -> (s_next, y) (see validation/sim/fast/horizon.py); ENTRY is replaced by its name. */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  int runs, threads, index, N, d, ns, np, ny, ne, status;
  const casadi_real *s0, *p, *e;
  casadi_real *s_blocks, *y;
} nnbs_fast_job;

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
    arg[0] = cur; arg[1] = job->e + (size_t)k * job->ne; arg[2] = p; res[0] = next; res[1] = y + (size_t)k * ny;
    if (ENTRY(arg, res, iw, w, 0)) return 1;
    swap = cur; cur = next; next = swap;
    if ((k + 1) % d == 0) memcpy(blocks + (size_t)((k + 1) / d) * ns, cur, sizeof(casadi_real) * ns);
  }
  arg[0] = cur; arg[1] = job->e + (size_t)N * job->ne; arg[2] = p; res[0] = next; res[1] = y + (size_t)N * ny;
  return ENTRY(arg, res, iw, w, 0);
}

static void *nnbs_fast_worker(void *p) {
  nnbs_fast_job *job = (nnbs_fast_job *)((void **)p)[0];
  int tid = (int)(size_t)((void **)p)[1], i, status = 0;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real **arg; casadi_real **res, *w, *s; casadi_int *iw;
  ENTRY_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = malloc(sizeof(*arg) * (sz_arg + 1)); res = malloc(sizeof(*res) * (sz_res + 1));
  iw = malloc(sizeof(*iw) * (sz_iw + 1)); w = malloc(sizeof(*w) * (sz_w + 2 * job->ns));
  if (!arg || !res || !iw || !w) status = 2;
  s = w ? w + sz_w : 0;
  for (i = tid; !status && i < job->runs; i += job->threads) status = nnbs_fast_run(job, i, arg, res, iw, w, s);
  free((void *)arg); free(res); free(iw); free(w);
  if (status) job->status = status;
  return 0;
}

int nnbs_fast_batch(int runs, int threads, const casadi_real *s0, const casadi_real *p, int np,
                    const casadi_real *e, int ne, int N, int d, int ns, int ny, casadi_real *s_blocks,
                    casadi_real *y) {
  nnbs_fast_job job;
  pthread_t pool[64];
  void *ctx[64][2];
  int k, started = 0;
  job.runs = runs; job.N = N; job.d = d; job.ns = ns; job.ny = ny; job.ne = ne; job.status = 0;
  job.np = np; job.s0 = s0; job.p = p; job.e = e; job.s_blocks = s_blocks; job.y = y;
  if (threads < 1) threads = 1;
  if (threads > 64) threads = 64;
  if (threads > runs) threads = runs > 0 ? runs : 1;
  job.threads = threads;
  for (k = 0; k < threads; ++k) { ctx[k][0] = &job; ctx[k][1] = (void *)(size_t)k; }
  for (k = 1; k < threads; ++k) {
    if (pthread_create(&pool[k], 0, nnbs_fast_worker, ctx[k]) == 0) ++started;
    else { job.status = 3; break; }
  }
  nnbs_fast_worker(ctx[0]);
  for (k = 1; k <= started; ++k) pthread_join(pool[k], 0);
  return job.status;
}
